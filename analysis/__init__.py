"""lmcb's analysis: run directories reduced to profile datasets, figures, tables, claims, reports
and the results database. It reads what the engine wrote; the runs themselves belong to lmcb.study."""

if __name__ != "lmcb.analysis":
    # The folder analysis/ is the package lmcb.analysis (pyproject.toml): one module, one name
    # (lmcb/engine's __init__ says why).
    raise ImportError(f"the analysis package is lmcb.analysis; it cannot be imported as {__name__!r}")
