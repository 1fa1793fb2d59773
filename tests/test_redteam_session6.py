"""Red-team mends of session 6, each with the case that showed it.

- ``[host] modes = n`` that keeps one of a pair of modes of one frequency (a round beam's two
  bending planes, in whatever basis the file chose) is refused in one line naming
  ``host.modes``: it kept an arbitrary direction of the motion (pn_mwe's T2 design was sized
  on a 358 kg "modal mass").
"""

from __future__ import annotations

import numpy as np
import pytest

from absorber_opt.design.study import load_study
from absorber_opt.errors import InputError
from absorber_opt.structures import load_structure

STUDY = """
[host]
kind = "modal"
model = "beam_modes_uff"
reference = "g11.T2"
modes = {modes}

[objective]
kind = "hinf"
band_hz = [300.0, 450.0]

[[absorbers]]
at = "g11.T2"
mass_ratio = 0.05
damping_ratio = [0.01, 0.5]
tuning_hz = [300.0, 600.0]

[[load_cases]]
forces = [{{dof = "g11.T2", amplitude_N = 1.0}}]
frequencies_hz = [400.0]

[solver]
methods = ["ipopt"]
"""


@pytest.mark.parametrize("modes,keep", [(1, "retain 2"), (3, "retain 2 or 4")])
def test_modes_that_split_a_pair_are_refused(tmp_path, modes, keep):
    f = load_structure("beam_modes_uff").frequencies_hz
    assert f[modes - 1] == f[modes]  # a pair, exactly as the file holds it
    path = tmp_path / "s.toml"
    path.write_text(STUDY.format(modes=modes))
    with pytest.raises(InputError) as e:
        load_study(path)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"{path}: host.modes: ") and keep in msg, msg


@pytest.mark.parametrize("modes", [2, 4])
def test_modes_that_keep_whole_pairs_load(tmp_path, modes):
    path = tmp_path / "s.toml"
    path.write_text(STUDY.format(modes=modes))
    st = load_study(path)
    assert st.host.n_modes == modes
    f = np.asarray(st.host.frequencies_hz)
    assert np.unique(np.round(f, 6)).size == modes // 2  # whole pairs


@pytest.mark.parametrize(
    "make",
    [
        lambda td: td.harmonic(60_000.0, [1.0], [1.0], 1.0, 2000.0),  # 1000 Hz at 2000 Hz
        lambda td: td.harmonic(30_000.0, [1.0, 2.5], [1.0, 1.0], 1.0, 2000.0),  # 1250 Hz
        lambda td: td.run_up(100.0, 1200.0, 1.0, 40.0, [1.0, 2.0], [1.0, 1.0]),  # 40 Hz at 40
    ],
)
def test_harmonics_at_or_above_nyquist_are_refused(make):
    """Sampled at or above half the rate, a harmonic aliases to a lower frequency: the
    simulation ran at the alias, silently."""
    from absorber_opt.analysis import time_domain as td

    with pytest.raises(InputError, match="Nyquist"):
        make(td)


def test_harmonics_below_nyquist_run():
    from absorber_opt.analysis import time_domain as td

    load = td.harmonic(59_000.0, [1.0], [1.0], 0.05, 2000.0)  # 983.3 Hz
    t = load.time_s
    np.testing.assert_allclose(load.force, np.cos(2 * np.pi * 59_000.0 / 60.0 * t), atol=1e-9)


def test_a_reference_no_mode_moves_is_named(tmp_path):
    """The beam_modes cantilever is clamped at grid 1: no mode moves it, so it has no modal
    mass for the mass ratios. The line named ``host.residual``; it names the reference."""
    model = load_structure("beam_modes_uff")
    assert not np.any(model.shapes[model.index("g1.T2")])  # clamped, as the file holds it
    path = tmp_path / "s.toml"
    path.write_text(STUDY.format(modes=2).replace('reference = "g11.T2"', 'reference = "g1.T2"'))
    with pytest.raises(InputError) as e:
        load_study(path)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"{path}: host.reference: ") and "g1.T2" in msg, msg
