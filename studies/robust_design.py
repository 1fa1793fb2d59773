from thesis_case.robust_design import run

from absorber_opt.report import study_main

raise SystemExit(study_main(run))
