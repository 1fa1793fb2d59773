"""The thesis case study: *Helicopter Tail Boom Vibration Analysis and Suppression*.

M. E. Funnell's thesis, reproduced and extended with absorber_opt. Each module is one study
(``run(out_dir) -> StudyResult``); :mod:`thesis_case.printed` holds the thesis's printed
numbers, for comparison only. ``absorber-opt reproduce`` finds this package as data.
"""

from absorber_opt.report import Case

CASE = Case(
    title="Helicopter tail boom vibration analysis and suppression: reproduction",
    intro=(
        "Every study of absorber_opt run against the thesis Helicopter Tail Boom Vibration "
        "Analysis and Suppression (M. E. Funnell). Each table sets the toolkit's values "
        "beside the thesis's printed ones; each figure names the thesis figure it "
        "reproduces. SI units throughout; frequencies in Hz."
    ),
    order=(
        "beam",
        "beam_design",
        "beam_verification",
        "imported_beam",
        "tail_boom",
        "rotor",
        "tail_boom_suppression",
        "applications",
        "closed_form_validation",
        "robust_design",
        "modal_design",
    ),
    departures_title="Where the toolkit departs from the thesis",
    departures_intro=(
        "Printed values checked against the thesis's own equations and physics, data the "
        "thesis leaves out and how they were filled, and the printed designs against the "
        "true optimum of their own problem."
    ),
)
