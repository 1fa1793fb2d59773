from thesis_case.closed_form_validation import run

from absorber_opt.report import study_main

raise SystemExit(study_main(run))
