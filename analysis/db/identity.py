"""The identity of a run: its id is a content hash of its resolved config and code version.

Editing a case's parameters (or the code) makes a new run id rather than silently reusing the old one.
"""
from __future__ import annotations

import hashlib
import json
import re


def canonical_json(obj) -> str:
    """JSON with sorted keys and no whitespace: the same value always gives the same text."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True)


def run_id_of(config: dict, code_version: str) -> str:
    """The run id: the first 16 hex digits of sha256 of canonical JSON of ``{code_version, config}``."""
    payload = canonical_json({"code_version": code_version, "config": config})
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


_CODE_VERSION = re.compile(r"^(?P<package>[^+]+)(?:\+g(?P<commit>[0-9a-fA-F]+)(?P<dirty>\.dirty)?)?$")


def parse_code_version(code_version: str) -> dict:
    """Split ``0.1.0+g338a134abcd.dirty`` into package version, git commit and dirty flag.

    The commit and flag are None when the version carries no git state (an install without git).
    """
    m = _CODE_VERSION.match(code_version or "")
    if not m:
        return {"package_version": code_version, "git_commit": None, "git_dirty": None}
    commit = m["commit"]
    return {"package_version": m["package"], "git_commit": commit,
            "git_dirty": None if commit is None else bool(m["dirty"])}
