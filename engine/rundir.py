"""What a run directory guarantees (docs/design.md, "The run directory"): one writer at a time,
nothing replaced without being asked, no temporary files of a crash left over.

- **Lock.** A run holds an exclusive ``flock`` on ``DIR/.lmcb.lock`` for its whole life, with its pid,
  host and start time written in the file. The kernel drops the lock when the process ends, however
  it ends (kill -9 included), so a lock file left behind by a dead run locks nothing and the next run
  takes it over; a second writer while the first lives is refused, naming the holder.
- **Nothing overwritten unasked.** ``check_contents`` refuses a fresh start in a directory that holds a
  run (of any status) or files that are not a run's, unless the caller resumes the run or forces a
  fresh start (``--force``, which names what it replaces and keeps files of other names);
  ``check_path`` refuses an empty path, ``/``, the home directory (and its ancestors), a repository's
  root and a file.
- **Temporaries.** Every file is written to a temporary name and renamed (``lmcb.engine.atomic``);
  ``clean_temporaries`` removes the temporaries of an earlier, crashed run when a run starts (under
  the lock, so never those of a live writer).
"""
from __future__ import annotations

import errno
import fcntl
import json
import os
import re
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path

LOCK = ".lmcb.lock"
RECORDS = ("record.json", ".last_record.json", ".last_status.json")
#: Names a run writes in its directory (besides temporaries).
#: ``profiles.partial.nc``: the time series of the snapshots before a parked run was resumed here
#: (``lmcb.study.parking``).
PARTIAL = "profiles.partial.nc"
RUN_FILES = frozenset({"scene.yaml", "rates.csv", "energy.csv", "checkpoint.h5", "checkpoint.prev.h5", "snapshots", PARTIAL,
                       LOCK, *RECORDS})
SNAPSHOT = re.compile(r"^snap_\d{5}\.h5$")


class RunDirError(ValueError):
    """An output directory the run refuses to write (in use, holding other files, dangerous)."""


_TEMPORARY = re.compile(r"^\.?(?P<base>.+?)\.tmp(?:-[0-9A-Za-z-]*)?$")


def is_temporary(name: str, in_snapshots: bool = False) -> bool:
    """A temporary of one of a run's own files, the write in progress (or crashed) of
    ``lmcb.engine.atomic``, a checkpoint or a snapshot: ``.NAME.tmp-PID``, ``NAME.tmp-PID-TOKEN`` or
    ``NAME.tmp``. Another program's ``*.tmp`` is not a run's and is left alone."""
    m = _TEMPORARY.match(name)
    if not m:
        return False
    base = m["base"]
    return bool(SNAPSHOT.match(base)) if in_snapshots else (base in RUN_FILES and base not in ("snapshots", LOCK))


def _repo_roots() -> set:
    """The checkout this package runs from (when it does), whose root no run may fill."""
    here = Path(__file__).resolve().parents[1]
    return {here} if (here / "pyproject.toml").exists() else set()


def check_path(out) -> Path:
    """``out`` as a Path, or ``RunDirError`` for a path no run may write into."""
    text = os.fspath(out)
    if not text.strip():
        raise RunDirError("--out: an empty path would write the run into the current directory; name a directory")
    path = Path(text)
    resolved = path.resolve()
    home = Path.home().resolve()
    if resolved == Path(resolved.anchor):
        raise RunDirError(f"--out {text}: refusing to write a run into the file system's root")
    if resolved == home or resolved in home.parents:
        raise RunDirError(f"--out {text}: refusing to write a run into the home directory {home}"
                          + ("" if resolved == home else " or above it") + "; name a directory of its own")
    if (resolved / ".git").exists() or resolved in _repo_roots():
        raise RunDirError(f"--out {text}: refusing to write a run into the root of a repository ({resolved}); "
                          "name a directory of its own")
    if path.exists() and not path.is_dir():
        raise RunDirError(f"--out {text}: is a file, not a directory")
    return path


@dataclass
class Contents:
    """What a directory holds, sorted into a run's files and the others."""
    run_files: list = field(default_factory=list)     # names a run writes (lock and temporaries left out)
    snapshots: int = 0
    checkpoints: int = 0
    temporaries: list = field(default_factory=list)
    foreign: list = field(default_factory=list)       # anything else (snapshots/x for a stray file there)
    status: str | None = None                          # the last record's status
    scene_yaml: str | None = None

    @property
    def holds_run(self) -> bool:
        return bool(self.run_files or self.snapshots)

    def run_label(self) -> str:
        return f"{self.status} run" if self.status else "unfinished run (no record)"

    def inventory(self) -> str:
        parts = [n for n in sorted(self.run_files)
                 if n not in ("snapshots", "checkpoint.h5", "checkpoint.prev.h5") and not n.startswith(".")]
        if self.snapshots:
            parts.append(f"{self.snapshots} snapshot{'s' * (self.snapshots != 1)}")
        if self.checkpoints:
            parts.append(f"{self.checkpoints} checkpoint{'s' * (self.checkpoints != 1)}")
        return ", ".join(parts)

    def foreign_label(self, limit: int = 3) -> str:
        shown = ", ".join(self.foreign[:limit])
        more = len(self.foreign) - limit
        return shown + (f" and {more} more" if more > 0 else "")


def survey(out: Path) -> Contents:
    """Sort the entries of ``out`` (absent: empty)."""
    c = Contents()
    out = Path(out)
    if not out.is_dir():
        return c
    for entry in sorted(out.iterdir(), key=lambda p: p.name):
        name = entry.name
        if is_temporary(name):
            c.temporaries.append(name)
        elif name == LOCK:
            continue
        elif name == "snapshots" and entry.is_dir() and not entry.is_symlink():
            for sub in sorted(entry.iterdir(), key=lambda p: p.name):
                if SNAPSHOT.match(sub.name):
                    c.snapshots += 1
                elif is_temporary(sub.name, in_snapshots=True):
                    c.temporaries.append(f"snapshots/{sub.name}")
                else:
                    c.foreign.append(f"snapshots/{sub.name}")
        elif name in RUN_FILES and name != "snapshots":
            c.run_files.append(name)
            c.checkpoints += name.startswith("checkpoint")
        else:
            c.foreign.append(name + ("/" if entry.is_dir() else ""))
    for name in RECORDS:
        if name in c.run_files:
            try:
                c.status = json.loads((out / name).read_text())["status"]
                break
            except (OSError, ValueError, KeyError, TypeError):
                continue
    if "scene.yaml" in c.run_files:
        try:
            c.scene_yaml = (out / "scene.yaml").read_text()
        except (OSError, UnicodeDecodeError):
            pass
    return c


def check_contents(out: Path, mode: str, same_scene=None) -> str | None:
    """Refuse what would replace files without being asked; returns, for ``mode="force"``, the
    sentence that says what the fresh start replaces (None when it replaces nothing).

    ``mode`` is how the run starts: ``fresh`` (nothing given), ``resume`` (``--resume``),
    ``if-same`` (``--resume-if-same``, the pipeline's mode: resume a checkpoint of this scene, else
    start afresh in the pipeline's own directory) or ``force``. ``same_scene(stored_yaml)`` says
    whether a directory's scene.yaml is of this scene (for ``resume`` without a checkpoint).
    """
    c = survey(out)
    if mode == "if-same":
        return None
    if mode == "force":
        if not (c.holds_run or c.foreign):
            return None
        text = (f"replacing the {c.run_label()} in {out} ({c.inventory()})" if c.holds_run
                else f"writing the run into {out}")
        if c.foreign:
            text += f"; {len(c.foreign)} other file{'s' * (len(c.foreign) != 1)} kept ({c.foreign_label()})"
        return text
    foreign = (f"{out} holds files that are not a run's ({c.foreign_label()}); choose an empty or new "
               "directory, or --force to write the run there (files of other names are kept)")
    if mode == "resume":
        if c.checkpoints:
            return None  # resumed (the checkpoint is validated next); other files are left alone
        if c.foreign and not c.holds_run:
            raise RunDirError(f"--resume: nothing to resume: {foreign}")
        if c.status == "completed":
            raise RunDirError(f"--resume: {out} holds a completed run but no checkpoint to resume from; --force to "
                              "run it again from the start")
        if c.scene_yaml is not None and same_scene is not None and not same_scene(c.scene_yaml):
            raise RunDirError(f"--resume: {out} holds a run of another scene (its scene.yaml) and no checkpoint; "
                              "resume with that scene, or --force to replace the run")
        return None  # a run killed before its first checkpoint (or an empty directory): starts afresh
    if c.holds_run:
        how = ("--force to run it again" if c.status == "completed" else
               ("--resume to continue it or " if c.checkpoints else "") + "--force to replace it")
        raise RunDirError(f"{out} already holds a {c.run_label()} ({c.inventory()}); {how}, or choose another --out")
    if c.foreign:
        raise RunDirError(foreign)
    return None


def _holder_text(info: dict) -> str:
    if not info:
        return "a process that has not written its name yet"
    return (f"pid {info.get('pid', '?')} on host {info.get('host', '?')}"
            + (f", case {info['case_id']}" if info.get("case_id") else "")
            + (f", since {info['started']}" if info.get("started") else ""))


def read_holder(out: Path) -> dict:
    try:
        return json.loads((Path(out) / LOCK).read_text() or "{}")
    except (OSError, ValueError):
        return {}


def _busy(out: Path, holder: dict | None = None) -> RunDirError:
    for _ in range(20):  # the holder writes its name just after taking the lock
        holder = holder or read_holder(out)
        if holder:
            break
        time.sleep(0.01)
    return RunDirError(f"{out} is in use by another run ({_holder_text(holder)}); wait for it to end or choose "
                       "another --out")


def probe(out: Path) -> None:
    """Refuse, without writing anything, a directory whose lock a live process holds."""
    lock = Path(out) / LOCK
    try:
        fd = os.open(lock, os.O_RDONLY)
    except FileNotFoundError:
        return
    except OSError:
        return  # unreadable: Lock.acquire reports it
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            raise _busy(out) from None
    finally:
        os.close(fd)  # closing drops a lock we took


class Lock:
    """The exclusive lock of a run directory (``with Lock(out, case_id=...):``)."""

    def __init__(self, out: Path, case_id: str | None = None):
        self.path = Path(out) / LOCK
        self.case_id = case_id
        self.fd = None
        self.previous = {}

    def acquire(self) -> "Lock":
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise RunDirError(f"cannot write in {self.path.parent}: {exc.strerror} ({errno.errorcode.get(exc.errno, exc.errno)})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise _busy(self.path.parent) from None
            raise RunDirError(f"cannot lock {self.path}: {exc.strerror}") from None
        self.previous = read_holder(self.path.parent)  # a dead run's (the kernel released its lock)
        info = {"pid": os.getpid(), "host": socket.gethostname(), "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "case_id": self.case_id}
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
        except OSError:
            pass  # a full disk: the lock holds all the same, only its label is missing
        self.fd = fd
        return self

    def release(self) -> None:
        if self.fd is not None:
            # The file stays: unlinking it would let a waiting run lock a file no longer in the directory.
            os.close(self.fd)
            self.fd = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()
        return False


def clean_temporaries(out: Path) -> list:
    """Remove the temporary files of earlier writes in ``out`` and ``out/snapshots`` (call under the
    lock: a live run's temporaries are its own); returns their names."""
    removed = []
    for name in survey(out).temporaries:
        try:
            (Path(out) / name).unlink()
            removed.append(name)
        except IsADirectoryError:
            continue
        except FileNotFoundError:
            continue
    return removed


def refuse_own_input(command: str, out, inputs) -> None:
    """Refuse an output that is one of the command's inputs, or one of the files of a run it reads
    (``lmcb export SNAP --out SNAP``, ``lmcb reduce RUN --out RUN/record.json``)."""
    if not os.fspath(out).strip():
        raise RunDirError(f"{command}: --out is empty; name the output file")
    target = Path(out).resolve()
    for given in inputs:
        source = Path(given).resolve()
        same = target == source
        if not same and target.exists() and source.exists():
            try:
                same = os.path.samefile(target, source)
            except OSError:
                same = False
        if same:
            raise RunDirError(f"{command}: --out {out} is the command's own input {given}; choose another output")
        if source.is_dir() and ((target.parent == source and target.name in RUN_FILES)
                                or source / "snapshots" in target.parents):
            raise RunDirError(f"{command}: --out {out} would replace {target.relative_to(source)} of the run {given} "
                              "that the command reads; choose another output")
