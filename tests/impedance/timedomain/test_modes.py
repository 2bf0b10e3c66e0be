"""impedance.timedomain.modes.fit_modes (issue 16: the simulator's verdict beside the dq
poles) against records whose modes are known in closed form."""

import math

import numpy as np
import pytest

from impedance.timedomain.modes import fit_modes


def _record(poles, amps, t):
    return sum((a * np.exp(p * t)).real for p, a in zip(poles, amps))


def test_recovers_damped_sinusoids_and_a_real_mode():
    t = np.arange(0, 0.3, 50e-6)
    poles = [17.0 + 2j * math.pi * 297.0, -43.0 + 2j * math.pi * 120.0, -2.4 + 0j]
    d = _record(poles, [1.0, 3.0 * np.exp(0.4j), 0.5], t)
    q = _record(poles, [0.3j, 1.0, -0.2], t)
    fit = fit_modes(t, np.vstack([d, q]), start=0.01)
    assert fit.residual < 1e-8
    assert fit.dominant == pytest.approx(poles[0], rel=1e-7)          # grows: largest at the end
    for p in poles:
        assert fit.nearest(p) == pytest.approx(p, abs=1e-5 * abs(p) + 1e-6)
    assert fit.oscillatory(above=100.0) == pytest.approx(poles[0], rel=1e-7)


def test_complex_channels_and_resampling():
    t = np.arange(0, 0.5, 50e-6)
    p = 5.98 + 2j * math.pi * 7.66
    z = 2.0 * np.exp(p * t) + 0.1 * np.exp((-40 + 2j * math.pi * 54.5) * t)
    fit = fit_modes(t, z, start=0.05, rate=500.0)
    assert fit.dominant == pytest.approx(p, rel=1e-6)
    assert fit.rate == pytest.approx(500.0)
    assert fit.window[0] == pytest.approx(0.05)


@pytest.mark.parametrize("kwargs, match", [({"rate": 0.0}, "rate"), ({"order": 0}, "order"),
                                           ({"start": 0.299}, "window")])
def test_bad_input(kwargs, match):
    t = np.arange(0, 0.3, 1e-3)
    with pytest.raises(ValueError, match=match):
        fit_modes(t, np.cos(t), **kwargs)
    with pytest.raises(ValueError, match="share"):
        fit_modes(t, np.cos(t)[:-1])
    with pytest.raises(ValueError, match="zero"):
        fit_modes(t, 0 * t)
