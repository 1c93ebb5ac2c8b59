# Default configuration of the workflow (checked against schemas/config.schema.yaml).
# Override on the command line: snakemake reproduce-all --config profile=smoke
profile: quick            # resolution profile of experiments/grid.yaml: smoke | quick | paper
selection: profile        # case selection: profile (the profile's own, experiments/grid.yaml) | paper (SPEC §7) | full | a listed one
grid: experiments/grid.yaml
figures: experiments/figures.yaml
reports: experiments/reports.yaml
claims: experiments/claims.yaml
calibration: experiments/calibration.yaml
accuracy_cost: experiments/accuracy_cost.yaml
resources: workflow/resources.yaml  # threads, memory and wall time of one run per profile and case family
record: results-of-record  # the shipped results of record (lmcb record)
from_record: auto          # restore recorded runs instead of running them: auto (every profile but smoke, and the calibration) | true | false
results: results
db_url: ""                # empty: sqlite:///<results>/lmcb.sqlite; or a SQLAlchemy URL (PostgreSQL)
threads_per_case: null    # numba threads of one run; null: the profile's (workflow/resources.yaml: 1 for smoke and quick)
