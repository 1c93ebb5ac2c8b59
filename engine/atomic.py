"""Small file helpers shared by the engine and the analysis: atomic text writes, JSON of numpy values,
and I/O errors that name their file and errno."""
from __future__ import annotations

import errno as errno_mod
import os
import re
from pathlib import Path

import numpy as np


def write_text_atomic(path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same directory and a rename, so a
    reader (or a killed job) never sees half a file under the final name. A failed write (a full
    disk) removes its temporary and raises an ``OSError`` naming ``path`` (``io_error``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise io_error(exc, path) from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


_HDF5_ERRNO = re.compile(r"errno = (\d+)")


def write_hdf5_file(target, fill) -> None:
    """Write a new HDF5 file ``target`` that ``fill(h5py_file)`` fills, without HDF5 touching the disk.

    The file is built in memory (HDF5's core driver) and its image written with plain file I/O,
    flushed to disk. HDF5 does not survive a failed write: a full disk under an h5py file left HDF5
    objects that failed again as they were freed and crashed the process at exit (a segfault,
    issue 26); ordinary I/O raises one ``OSError`` (``io_error``), and ``target`` is removed.
    """
    import uuid

    import h5py

    target = Path(target)
    with h5py.File(f"{target.name}-{uuid.uuid4().hex}", "w", driver="core", backing_store=False,
                   block_size=2**20) as f:
        fill(f)
        f.flush()
        image = f.id.get_file_image()
    created = False
    try:
        with open(target, "xb") as fh:
            created = True
            fh.write(image)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as exc:
        if created:
            target.unlink(missing_ok=True)
        raise io_error(exc, target) from exc
    except BaseException:
        if created:
            target.unlink(missing_ok=True)
        raise


def write_hdf5_atomic(path, fill, tmp=None) -> None:
    """``write_hdf5_file`` to a temporary (default ``.NAME.tmp-PID`` beside ``path``) renamed to
    ``path``; a failure raises an ``OSError`` naming ``path`` and leaves no temporary."""
    path = Path(path)
    tmp = Path(tmp) if tmp is not None else path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write_hdf5_file(tmp, fill)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise io_error(exc, path) from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    fsync_directory(path.parent)


def fsync_directory(directory) -> None:
    """Make a rename in ``directory`` durable (best effort: not every file system syncs a directory)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def io_error(exc: OSError, path) -> OSError:
    """``exc`` as an ``OSError(errno, strerror, path)``: the final file's name rather than a
    temporary's, and the errno that HDF5 reports inside its message only (``errno = 28``)."""
    code = exc.errno
    if code is None:
        found = _HDF5_ERRNO.search(str(exc))
        code = int(found.group(1)) if found else None
    strerror = os.strerror(code) if code else (exc.strerror or str(exc))
    return OSError(code, strerror, os.fspath(path))


def describe_io_error(exc: OSError) -> dict:
    """The JSON of an I/O failure for record.json: errno, its symbol, the message and the file."""
    code = exc.errno
    return {"errno": code, "code": errno_mod.errorcode.get(code) if code else None,
            "message": exc.strerror or str(exc), "file": exc.filename}


def jsonable(obj):
    """``json.dumps(default=...)`` for numpy scalars and arrays."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
