"""A benchmark's table, with its provenance, into benchmarks/results/BLOCK.md and a document's generated block."""
from __future__ import annotations

import datetime
import shlex
import socket
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def publish(target: str, lines: list[str], script: str, argv: list[str], how: str) -> None:
    """Write ``lines`` under a line naming the command, date, code version and host (``how``: how it was
    measured) to benchmarks/results/BLOCK.md and into the block BLOCK of FILE (``target`` = FILE:BLOCK)."""
    from lmcb.analysis.publish import replace_block
    from lmcb.engine.atomic import write_text_atomic
    from lmcb.engine.provenance import code_version

    doc, block = target.rsplit(":", 1)
    command = f"python benchmarks/{script} " + shlex.join(argv)
    head = (f"_Measured by `{command}` on {datetime.date.today().isoformat()} at {code_version()} on "
            f"{socket.gethostname()}; {how}._")
    body = "\n".join([head, ""] + lines)
    out = ROOT / "benchmarks" / "results" / f"{block}.md"
    out.parent.mkdir(exist_ok=True)
    write_text_atomic(out, body + "\n")
    replace_block(ROOT / doc, block, body)
    print(f"wrote {out} and the block {block!r} of {doc}")
