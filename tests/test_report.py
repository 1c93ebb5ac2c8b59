"""The Snakemake report holds the results (issue 28): after the smoke pipeline,
`snakemake reproduce-all --report report.html` writes one self-contained page whose categories are
the figures, tables, claims, comparison reports, kernels and verification, and headless Chromium
renders it (the report is a JavaScript application: the DOM is checked after it ran).

Runs in the pipeline's worker, after tests/test_pipeline.py (SESSION_OUTPUTS); skips without it,
and the Chromium part skips without Debian's chromium (apt-get install chromium)."""
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import pytest

from conftest import SESSION_OUTPUTS
from test_pipeline import PROFILE, snakemake

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)
CATEGORIES = ("Figures of the paper", "Tables", "Claims", "Comparison reports", "Kernels (App. A.2)", "Verification")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    results = SESSION_OUTPUTS.get("smoke_results")
    if results is None:
        pytest.skip("needs the smoke pipeline's results: run with tests/test_pipeline.py in one process (make test)")
    out = tmp_path_factory.mktemp("report") / "report.html"
    res = snakemake("reproduce-all", "--report", str(out), "--config", f"profile={PROFILE}", f"results={results}",
                    timeout=900)
    assert res.returncode == 0, (res.stdout + res.stderr)[-4000:]
    return out


def test_the_report_embeds_every_result(report):
    text = report.read_text()
    for k in range(1, 40):
        assert f"fig{k:02d}.png" in text, k
    for name in ("claims.html", "rates.html", "stability.html", "kernels-g1.1.html", "figA40.png", "sod.png"):
        assert name in text, name
    for category in CATEGORIES:
        assert category in text, category


class _NavText(HTMLParser):
    """The text inside the page's outermost <nav> (the menu nests a <nav> of its own, the breadcrumb)."""

    def __init__(self):
        super().__init__()
        self.depth, self.parts = 0, []

    def handle_starttag(self, tag, attrs):
        self.depth += tag == "nav"

    def handle_endtag(self, tag):
        self.depth -= tag == "nav" and self.depth > 0

    def handle_data(self, data):
        if self.depth:
            self.parts.append(data)


def _menu(dom):
    parser = _NavText()
    parser.feed(dom)
    return " ".join(parser.parts)


@pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed (Debian: apt-get install chromium)")
def test_headless_chromium_renders_the_report(report):
    with tempfile.TemporaryDirectory() as profile_dir:
        cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={profile_dir}",
               "--virtual-time-budget=15000", "--dump-dom", report.as_uri()]
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
        shot = report.with_name("report.png")
        subprocess.run([*cmd[:-2], "--window-size=1400,1000", f"--screenshot={shot}", report.as_uri()],
                       capture_output=True, text=True, timeout=180)
    dom = res.stdout
    assert res.returncode == 0 and "<body" in dom, res.stderr[-2000:]
    # the application ran: the page's markup has no menu, the rendered DOM has one with the results
    assert "<nav" not in report.read_text() and "<nav" in dom
    menu = _menu(dom)
    for entry in ("Workflow", "Statistics", "Results"):
        assert entry in menu, (entry, menu[:500])
    for category in CATEGORIES:  # the results' data, read by the application
        assert category in dom, category
    assert shot.stat().st_size > 10_000  # a picture of the page, for a person to look at
