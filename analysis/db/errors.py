"""The errors of the results database: every failure is a ``DatabaseError`` with a message meant for the user."""
from __future__ import annotations


class DatabaseError(Exception):
    """Any failure of the results database, with a message meant for the user."""


class DatabaseLocked(DatabaseError):
    """Another writer held the database for longer than the busy timeout; nothing was written."""


class RunDirError(DatabaseError, ValueError):
    """A run directory (or an artefact) that cannot be ingested: missing, corrupt or inconsistent."""


class RunNotFound(DatabaseError, LookupError):
    """No run matches a run id, id prefix or case id."""
