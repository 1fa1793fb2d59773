"""``absorber-opt rotor [MODEL] [--speeds V ...] [--json]``: tail-rotor trim and hub loads."""

from __future__ import annotations

import argparse

from absorber_opt.errors import InputError

MAX_SPEEDS = 100_000  # 0.15 s each: about four hours, linear


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "rotor",
        help="tail-rotor trim, flapping and hub loads across forward speed",
        description="Trim the helicopter (main-rotor torque balanced by the tail-rotor thrust) "
        "and compute the tail rotor's collective pitch, flapping and hub loads at each forward "
        "speed. JSON: tail_arm_m, blades, rpm, and points = [{speed_m_s, collective_deg, "
        "tail_thrust_N, main_torque_Nm, tail_torque_Nm, h_force_mean_N, z_force_mean_N, "
        "flapping_deg {beta0, A1, B1} (first harmonics of the periodic flapping solution, "
        "beta = beta0 + A1 cos psi + B1 sin psi), flapping_closed_form_deg (Bramwell's "
        "first-harmonic forms), "
        "z_force_harmonics_N "
        "[amplitude of harmonic 0 (mean), 1, 2, ..., 12 per rev]}]. The Z-force acts along the "
        "tail-rotor shaft, positive in the thrust direction.",
    )
    p.add_argument(
        "model",
        nargs="?",
        default="helicopter",
        help="helicopter model file or shipped model name (default: helicopter)",
    )
    p.add_argument(
        "--speeds",
        nargs="+",
        type=float,
        metavar="V",
        default=None,
        help="forward speeds, m/s, within the model's range (default: 0 15 30 45)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from absorber_opt.cli import print_json
    from absorber_opt.excitation.hub_loads import DEFAULT_SPEEDS_M_S, rotor_report
    from absorber_opt.excitation.model import load_helicopter

    heli = load_helicopter(args.model)
    speeds = args.speeds if args.speeds is not None else DEFAULT_SPEEDS_M_S
    for v in speeds:
        try:
            heli.check_speed(v)
        except InputError as exc:
            raise InputError(f"--speeds: {exc}") from None
    if len(speeds) > MAX_SPEEDS:
        raise InputError(f"--speeds: {len(speeds)} speeds; at most {MAX_SPEEDS} in one run")
    report = rotor_report(heli, speeds, show_progress=not args.json)
    print_json(report) if args.json else print(_text(report))
    return 0


def _text(r: dict) -> str:
    lines = [
        f"{r['model']}: {r['blades']}-bladed tail rotor at {r['rpm']:g} rpm "
        f"(1/rev {r['frequency_1rev_hz']:g} Hz), tail arm {r['tail_arm_m']:g} m, "
        f"Lock number {r['lock_number']:.3f}",
        f"{'V m/s':>6}{'theta deg':>10}{'T_t N':>9}{'Q_main Nm':>11}{'Q_tail Nm':>10}"
        f"{'H mean N':>9}{'beta0':>7}{'A1':>7}{'B1':>7}  Z harmonics N (0, 1, 2, ... per rev)",
    ]
    for p in r["points"]:
        f = p["flapping_deg"]
        zs = p["z_force_harmonics_N"][:9]
        floor = 1e-9 * max(abs(a) for a in zs)  # round-off of the cancelling harmonics
        z = " ".join(f"{a:.4g}" if abs(a) > floor else "0" for a in zs)
        lines.append(
            f"{p['speed_m_s']:6.1f}{p['collective_deg']:10.3f}{p['tail_thrust_N']:9.1f}"
            f"{p['main_torque_Nm']:11.1f}{p['tail_torque_Nm']:10.2f}{p['h_force_mean_N']:9.2f}"
            f"{f['beta0']:7.3f}{f['A1']:7.3f}{f['B1']:7.3f}  {z}"
        )
    lines.append("flapping in degrees: beta = beta0 + A1 cos psi + B1 sin psi")
    return "\n".join(lines)
