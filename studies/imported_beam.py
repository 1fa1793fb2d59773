from thesis_case.imported_beam import run

from absorber_opt.report import study_main

raise SystemExit(study_main(run))
