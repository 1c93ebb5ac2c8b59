"""The analysis commands of ``lmcb`` (the pipeline's reduce, figure, table and report steps).

    lmcb reduce RUN_DIR [--profile P] [--out FILE]      profile dataset of one run (netCDF)
    lmcb combine FILE... --out FILE                     one dataset across cases (case axes as coordinates)
    lmcb figure FIG_ID --datasets FILE... --out PNG     one of the paper's figures
    lmcb rates-table FILE... --out DIR                  mean rates (CSV + Markdown)
    lmcb compare A B [C ...] --out HTML                 comparison report (case ids, run ids, report names)
    lmcb claims [--profile P] --out DIR                 the paper's claims C1-C14 judged (CSV, Markdown, HTML)
    lmcb claims --versus P1 P2 [...]                    verdicts side by side across profiles / code versions
"""
from __future__ import annotations

import logging
from pathlib import Path

from lmcb import experiments

log = logging.getLogger("lmcb.analysis")


def _cmd_reduce(args) -> int:
    from lmcb.analysis.reduce import case_axes_coords, reduce_run, write_dataset
    from lmcb.engine.rundir import refuse_own_input
    from lmcb.study.grid import Grid, GridError

    run_dir = Path(args.run_dir)
    if args.out is not None:
        refuse_own_input("lmcb reduce", args.out, [run_dir])
    axes = None
    try:
        axes = case_axes_coords(Grid.load(args.grid or experiments.path("grid.yaml")).parse(run_dir.name))
    except GridError:
        log.info("%s is not a grid case id: the dataset carries no case axes", run_dir.name)
    ds = reduce_run(run_dir, profile=args.profile, axes=axes)
    out = Path(args.out) if args.out else run_dir / "profiles.nc"
    write_dataset(ds, out)
    print(f"{out}: {ds.sizes['time']} snapshots, status {ds.attrs['status']}"
          + (f", skipped {ds.attrs['skipped_snapshots']}" if ds.attrs["skipped_snapshots"] else ""))
    return 0


def _cmd_combine(args) -> int:
    from lmcb.analysis.reduce import combine, write_dataset
    from lmcb.engine.rundir import refuse_own_input

    refuse_own_input("lmcb combine", args.out, args.datasets)
    ds = combine(args.datasets)
    write_dataset(ds.reset_index("case"), args.out)  # netCDF stores the case axes as plain coordinates
    print(f"{args.out}: {ds.sizes['case']} cases")
    return 0


def _cmd_figure(args) -> int:
    from lmcb.analysis.figures import draw_figure, load_figure_specs
    from lmcb.engine.rundir import refuse_own_input

    refuse_own_input("lmcb figure", args.out, args.datasets or ())
    specs = load_figure_specs(args.figures or experiments.path("figures.yaml"))
    datasets = {}
    from lmcb.analysis.reduce import open_profiles

    for path in args.datasets or ():
        ds = open_profiles(path)
        datasets[ds.attrs["case_id"]] = ds
    draw_figure(args.fig_id, datasets, args.out, specs)
    print(f"{args.out}")
    return 0


def _cmd_rates_table(args) -> int:
    from lmcb.analysis.tables import write_rates_table

    df = write_rates_table(args.datasets, args.out)
    print(f"{args.out}/rates.csv, rates.md: {len(df)} runs")
    return 0


def _cmd_compare(args) -> int:
    from lmcb.analysis.compare import resolve_items, write_report
    from lmcb.engine.scene import load_yaml

    reports_file = Path(args.reports or experiments.path("reports.yaml"))
    reports = load_yaml(reports_file.read_text()) if reports_file.is_file() else {}
    items = resolve_items(args.items, args.profile, args.results, args.db_url, reports)
    if len(args.items) == 1 and args.items[0] in reports:
        title, description = f"{args.items[0]} ({args.profile})", reports[args.items[0]].get("description", "")
    else:
        title, description = f"Comparison ({args.profile}): " + " vs ".join(args.items), ""
    out = args.out or f"{args.results}/{args.profile}/reports/compare-{'-vs-'.join(args.items)[:120]}.html"
    path = write_report(items, out, title, description)
    print(f"{path} and {path.with_suffix('.md')}")
    return 0


def _cmd_claims(args) -> int:
    from lmcb.analysis import claims
    from lmcb.analysis.db import connect

    db = connect(args.db_url or f"sqlite:///{args.results}/lmcb.sqlite")
    if args.versus:
        print(claims_versus(db, args.versus).to_markdown(index=False))
        return 0
    from lmcb.study.grid import Grid

    data = claims.CaseData(args.results, args.profile, db)
    table = claims.load_claims(args.claims or experiments.path("claims.yaml"))
    verdicts = claims.evaluate(data, table)
    grid = Grid.load(args.grid or experiments.path("grid.yaml"))
    judged_at = claims.profiles_judging(table, {p: grid.cases(grid.profile(p).selection) for p in grid.profiles})
    out = args.out or f"{args.results}/{args.profile}/claims"
    settled = {v.claim_id: claims.settling(data, v.cases) for v in verdicts}
    df = claims.write_claims(verdicts, out, args.profile, provenance=data.integration_note(), judged_at=judged_at,
                             settled=settled)
    claims.record(verdicts, db, args.profile)
    print(df[["claim", "verdict", "value", "threshold"]].to_markdown(index=False))
    print(f"{out}/claims.csv, claims.md, claims.html; verdicts recorded in {db.where}")
    return 0


def claims_versus(db, labels):
    """Verdicts per claim for each profile (or ``profile@code_version``) from the database."""
    import pandas as pd

    frame = db.claims()
    runs = db.runs()[["run_id", "code_version"]]
    frame = frame.merge(runs, on="run_id", how="left")
    columns = {}
    for label in labels:
        profile, _, version = label.partition("@")
        sel = frame[frame["profile"] == profile]
        if version:
            sel = sel[sel["code_version"].astype(str).str.startswith(version)]
        sel = sel.sort_values("recorded").groupby("claim_id").tail(1)
        columns[label] = sel.set_index("claim_id")["verdict"]
    table = pd.DataFrame(columns).reindex(sorted(frame["claim_id"].unique(), key=lambda c: int(c[1:])))
    table["changed"] = table.nunique(axis=1, dropna=False) > 1
    return table.rename_axis("claim").reset_index()


def add_commands(sub) -> None:
    """Register the analysis subcommands on the ``lmcb`` parser."""
    reduce = sub.add_parser("reduce", help="reduce a run's snapshots to its profile dataset (netCDF)")
    reduce.add_argument("run_dir")
    reduce.add_argument("--profile", default=None, help="resolution profile the run used (recorded)")
    reduce.add_argument("--out", default=None, help="output file (default RUN_DIR/profiles.nc)")
    reduce.add_argument("--grid", default=None, help="grid file (default experiments/grid.yaml)")
    reduce.set_defaults(func=_cmd_reduce)

    comb = sub.add_parser("combine", help="combine profile datasets across cases")
    comb.add_argument("datasets", nargs="+")
    comb.add_argument("--out", required=True)
    comb.set_defaults(func=_cmd_combine)

    fig = sub.add_parser("figure", help="draw one of the paper's figures from profile datasets")
    fig.add_argument("fig_id", help="fig01 ... fig39")
    fig.add_argument("--datasets", nargs="*", help="profile datasets of the figure's cases")
    fig.add_argument("--out", required=True, help="PNG file")
    fig.add_argument("--figures", default=None, help="figure definitions (default experiments/figures.yaml)")
    fig.set_defaults(func=_cmd_figure)

    rates = sub.add_parser("rates-table", help="mean rates of each run (CSV + Markdown)")
    rates.add_argument("datasets", nargs="+")
    rates.add_argument("--out", required=True, help="output directory")
    rates.set_defaults(func=_cmd_rates_table)

    cmp_ = sub.add_parser("compare", help="comparison report across cases, runs or a standard report")
    cmp_.add_argument("items", nargs="+", help="case ids, run ids (results database) or report names")
    cmp_.add_argument("--profile", default="quick")
    cmp_.add_argument("--results", default="results")
    cmp_.add_argument("--db-url", default=None, help="results database (default: sqlite under --results)")
    cmp_.add_argument("--reports", default=None, help="standard reports (default: experiments/reports.yaml)")
    cmp_.add_argument("--out", default=None, help="HTML file (the Markdown summary goes beside it)")
    cmp_.set_defaults(func=_cmd_compare)

    cl = sub.add_parser("claims", help="judge the paper's claims C1-C14 from a profile's results")
    cl.add_argument("--profile", default="quick")
    cl.add_argument("--results", default="results")
    cl.add_argument("--db-url", default=None)
    cl.add_argument("--claims", default=None,
                    help="the claims, their cases and thresholds (default: experiments/claims.yaml)")
    cl.add_argument("--out", default=None, help="output directory (default RESULTS/PROFILE/claims)")
    cl.add_argument("--grid", default=None, help="grid file: which profiles run each claim's cases "
                                                  "(default: experiments/grid.yaml)")
    cl.add_argument("--versus", nargs="+", metavar="PROFILE[@VERSION]",
                    help="print the recorded verdicts of these profiles (or profile@code-version) side by side")
    cl.set_defaults(func=_cmd_claims)
