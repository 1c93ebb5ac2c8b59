$schema: "https://json-schema.org/draft/2020-12/schema"
description: Configuration of the LMCB workflow (workflow/config.yaml).
type: object
additionalProperties: false
required: [profile, selection, grid, figures, reports, claims, calibration, accuracy_cost, resources, record, from_record,
  results, db_url, threads_per_case]
properties:
  profile:
    type: string
    description: resolution profile of the grid file (smoke, quick, paper); checked against the grid
  selection:
    type: string
    description: >-
      which cases reproduce_all runs: profile (the profile's own selection), paper (SPEC §7), full (the
      factorial) or a selection listed in the grid file
  grid: {type: string, description: the grid file}
  figures: {type: string, description: which family and cases draw each paper figure}
  reports: {type: string, description: the standard comparison reports}
  claims: {type: string, description: the paper's claims, their cases and thresholds}
  calibration: {type: string, description: the stream calibration's readings, cases and targets}
  accuracy_cost: {type: string, description: the accuracy-cost study's choices, problems and profiles}
  resources: {type: string, description: 'job resources of one run per profile and case family (lmcb.study.jobs)'}
  record: {type: string, description: folder of the shipped results of record (lmcb record)}
  from_record:
    description: >-
      restore recorded runs into results/ instead of running them: auto (every profile but smoke, and the
      calibration), true (every recorded run), false (run everything)
    enum: [auto, true, false, "true", "false"]
  results: {type: string, description: output root}
  db_url: {type: string, description: results database URL (empty = SQLite under results)}
  threads_per_case:
    type: [integer, "null"]
    minimum: 1
    description: numba threads per run (null = the profile's, from the resources file)
