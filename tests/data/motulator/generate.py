"""Generate the motulator check data: a dq admittance scan and time-domain truth.

An external check of the toolkit: a grid-forming converter model that nobody
here wrote (motulator, Aalto University), its output admittance measured by
motulator's own simulation, and its stability on several grid inductances
decided by time-domain simulation of the same nonlinear model. The test
``tests/impedance/test_motulator_scan.py`` judges the stored scan with the
toolkit and compares with the stored truth; it needs neither motulator nor
this script.

Software used (this script is not run by the test suite)
----------------------------------------------------------
* Python 3.12.1 (pyenv), motulator 0.18.0, motulator-impedance 0.1.3,
  numpy 2.5.5, scipy 1.18.1 (motulator needs Python >= 3.12)::

      ~/.pyenv/versions/3.12.1/bin/python -m venv /work/venv_motu
      /work/venv_motu/bin/pip install motulator==0.18.0 motulator-impedance==0.1.3
      cd tests/data/motulator && /work/venv_motu/bin/python generate.py

  It takes about fifteen minutes on two cores and writes, beside itself,
  ``scan.csv`` (the converter's dq admittance, the toolkit's scan CSV
  format; 56 frequencies log-spaced over 2..900 Hz and 81 linear over
  250..450 Hz, around the converter's own mode), ``scan_check.csv`` (the same at a few frequencies, measured
  behind a different grid inductance) and ``truth.csv`` (one time-domain
  simulation per grid inductance).

The model
---------
motulator's example ``examples/grid/grid_forming/plot_13kva_rfpsc_gfm.py``
("12.5-kVA, RFPSC-GFM"): reference-feedforward power-synchronisation control
(Harnefors, Rahman, Hinkkanen, Routimo, IEEE Trans. Power Electron., 2020,
``control.PowerSynchronizationController``) of a two-level converter on an
L filter. Base values from ``utils.NominalValues(U=400, I=18, f=50,
P=12.5e3)``: u_b = sqrt(2/3) 400 V = 326.6 V (peak, phase), i_b = sqrt(2) 18 A
= 25.46 A, Z_b = 12.83 Ohm, L_b = 40.83 mH, w_b = 2 pi 50 rad/s. As in the
example: L_f = 0.15 L_b = 6.125 mH, R_f = 0.05 Z_b = 0.6415 Ohm, controller
R = 0.05 Z_b, i_max = 1.3 i_b, DC bus 650 V, voltage reference u_b, grid
source e_g = u_b at 50 Hz, grid R_g = 0.

Changed from the example, to put a stability boundary inside the studied
range (the example's own tuning, R_a = 0.2 Z_b at 10 kHz, is stable from a
stiff bus to 8 p.u. of grid inductance at zero power, and, like the
disturbance-observer controller, becomes unstable only as the power angle
reaches its static limit, where no equilibrium is left to scan):

* sampling period T_s = 500 us (2 kHz instead of 8 or 10 kHz) and active
  resistance R_a = 1.2 Z_b = 15.40 Ohm (instead of 0.2 Z_b): the active
  resistance feeds the converter current back with a delay of about 1.5
  samples, and over a small total inductance L_f + L_g that loop is
  unstable. The converter is then unstable on a stiff bus and stabilised by
  grid inductance -- the grid-forming converter's stiff-grid limit.
* zero power reference and u_ref = e_g: the equilibrium is i = 0 with the PCC
  voltage equal to e_g for every grid inductance, so a single scan holds the
  operating point of every case (nothing to rescan per grid strength).

The scan
--------
motulator-impedance's ``measure_output_admittance`` holds the PCC with a stiff
source, on which this converter is unstable, so it cannot be used here. The
scan uses the same injection and DFT (its ``_measure_at_frequency``, with its
``ThreePhaseSourceWithSignalInjection``), but keeps a grid inductance L_m
between the injecting source and the PCC, where the converter is stable:
the excitation is a voltage in the source's synchronous frame, the PCC
voltage ``u_g`` and the converter's grid current ``i_g`` are Fourier
transformed, and ``Y = -I inv(U)`` (rows i_d, i_q; columns the d and q
excitations). For a linear(ised) converter ``i = -Y u_pcc`` whatever drives
``u_pcc``, so L_m should not matter: ``scan_check.csv`` repeats a few
frequencies behind a different L_m as a check. L_m = 0.3 L_b, check 0.6 L_b.

The stored files were made by this script in pieces (truth; the 56 log-spaced
frequencies; the 81 dense ones, added when the first scan was too coarse for
the toolkit to decide near 335 Hz; the check), each by the same functions:
each frequency is measured from a copy of the same settled model with an
amplitude that depends on the frequency only, so one run reproduces them.
The check agrees within 0.7 % up to 170 Hz and differs by 7 % at 414 Hz.

Conventions of the stored scan (those of ``impedance.Scan``): admittance
``Y = i / v``, ``i`` the current from the bus *into* the converter (motulator's
``i_g`` flows out of it, hence the minus sign), ``v`` the PCC voltage, both as
space vectors (motulator's peak-valued scaling; a ratio, so the same as the
per-phase admittance); real dq frame with d on the PCC voltage, rows the
currents (i_d, i_q), columns the voltages (v_d, v_q): the column ``Ydq`` is
``d i_d / d v_q`` -- motulator-impedance's ``Y_c[0, 1]``, which it names
``Y_qd``. The frequency is the excitation frequency in the synchronous frame
(a dq frequency) [Hz]. Operating point: P = Q = 0, U = 230.94 V rms phase.

``open_loop_rhp_poles = 2``: the converter alone on a stiff bus (L_g = 0 in
``truth.csv``) is unstable with one growing oscillation, i.e. one complex
pair of poles in the real dq frame. This is read from the simulation, not
derived.

The truth
---------
For each grid inductance L_g (R_g = 0) the example's system is simulated
with N_eval = 4 output points per sampling period (solver defaults: RK45,
rtol 1e-3): 0.4 s on L_g = 0.3 L_b to settle at the equilibrium (motulator
starts the converter voltage at zero, a kick of about 1 p.u.), then the grid
inductance is switched to the case's L_g (the equilibrium i = 0 is the same,
so nothing jumps) and 1 s simulated; a power-reference pulse of 0.02 p.u.
for 5 ms at t = 0.45 s disturbs it. The deviation is the converter current
``x = i_c exp(-j w_b t)`` (synchronous frame) at the sampling instants (between
them the zero-order hold leaves a ripple of about 0.03 p.u. at 2 kHz), less
its final mean (its settled value before the switch when it leaves the
linear range). Its
envelope (the largest |x| in each 2 ms window) is fitted by
``log env = a + sigma t`` over the windows (none during the pulse, none
after the first one out of range; an unstable case may grow from numerical
noise before the pulse) where
1e-5 i_b < env < 0.1 i_b (the linear range; at most 0.6 s): ``sigma``
[1/s] is the growth rate, ``stable`` is ``sigma < 0``. The oscillation
frequency is the peak of the spectrum of ``x`` over the same span, in the
synchronous frame (``f_dq``, the toolkit's dq frequency) and in the
stationary frame (``f_dq + 50``, signed as the peak is).
"""

import csv
import multiprocessing as mp
import sys
from copy import deepcopy
from pathlib import Path

import numpy as np
from motulator.grid import control, model, utils
from motulator_impedance import grid as mi_grid
from motulator_impedance._sweep import run_frequency_sweep, simulate

HERE = Path(__file__).resolve().parent

NOM = utils.NominalValues(U=400, I=18, f=50, P=12.5e3)
BASE = utils.BaseValues.from_nominal(NOM)
T_S = 500e-6              # sampling period [s]
R_A = 1.2 * BASE.Z        # active resistance [Ohm]
L_F = 0.15 * BASE.L       # filter inductance [H]
R_F = 0.05 * BASE.Z       # filter resistance [Ohm]
L_MEASURE = 0.3 * BASE.L  # grid inductance behind which the scan is measured [H]
L_CHECK = 0.6 * BASE.L    # ... and the check scan [H]
ABS_U_E = 0.01 * BASE.u   # excitation at 2 Hz [V]; 5 times that at 900 Hz, linear in log f
FREQS_COARSE = np.geomspace(2.0, 900.0, 56)
FREQS_DENSE = np.linspace(250.0, 450.0, 81)   # around the converter's own mode (~335 Hz dq)
FREQS = np.unique(np.concatenate([FREQS_COARSE, FREQS_DENSE]))   # dq frequencies of the scan [Hz]
FREQS_CHECK = FREQS_COARSE[::8]
#: grid inductances of the time-domain truth [p.u. of L_b]
LG_PU = (0.0, 0.03, 0.05, 0.06, 0.07, 0.08, 0.09, 0.10, 0.12, 0.15, 0.2, 0.3, 0.5, 1.0, 2.0)
T_SWITCH = 0.4            # settle on L_PRE, then switch to the case's L_g [s]
L_PRE = 0.3 * BASE.L      # [H]
PULSE = (0.45, 0.005, 0.02)  # start [s], length [s], height [p.u. of P_nom]
T_STOP = 1.4
WINDOW = 0.002            # envelope window [s]
FLOOR = 1e-5              # lower end of the fitted envelope [p.u. of i_b]
CEILING = 0.1             # upper end [p.u. of i_b]


def pulse(t):
    t0, dt, h = PULSE
    return h * NOM.P * float(t0 < t < t0 + dt)


def system(L_g, source):
    """motulator's RFPSC example system with the changes stated in the header."""
    ac_filter = model.LFilter(L_f=L_F, R_f=R_F, L_g=L_g, R_g=0.0)
    converter = model.VoltageSourceConverter(u_dc=650)
    mdl = model.GridConverterSystem(converter, ac_filter, source)
    cfg = control.PowerSynchronizationControllerCfg(
        i_max=1.3 * BASE.i, u_nom=BASE.u, w_nom=BASE.w, R=0.05 * BASE.Z, R_a=R_A, T_s=T_S)
    ctrl = control.GridConverterControlSystem(control.PowerSynchronizationController(cfg))
    ctrl.set_ac_voltage_ref(BASE.u)
    return mdl, ctrl


def truth_case(L_g_pu):
    mdl, ctrl = system(L_PRE, model.ThreePhaseSource(w_g=BASE.w, e_g=BASE.u))
    ctrl.set_power_ref(pulse)
    sim = model.Simulation(mdl, ctrl, show_progress=False)
    sim.simulate(t_stop=T_SWITCH, N_eval=4)
    mdl.ac_filter.L_g = L_g_pu * BASE.L           # at the equilibrium i = 0: no jump
    res = sim.simulate(t_stop=T_STOP, N_eval=4)
    t = res.mdl.t
    k = np.round(t / T_S)
    keep = (t > T_SWITCH - 0.01) & np.isclose(t, k * T_S, rtol=0, atol=1e-9)   # the sampling instants
    t = t[keep]
    x = res.mdl.ac_filter.i_c_ab[keep] * np.exp(-1j * BASE.w * t) / BASE.i
    x_pre = x[t <= T_SWITCH][-1]                  # settled, before the switch
    x_end = x[t > t[-1] - 0.2].mean()
    x = x - (x_end if np.max(np.abs(x - x_pre)) < 0.05 else x_pre)
    t_start = PULSE[0] + PULSE[1] + 0.005
    edges = np.arange(T_SWITCH, t[-1] - WINDOW, WINDOW)
    centres, env = [], []
    for a in edges:
        m = (t >= a) & (t < a + WINDOW)
        k = np.argmax(np.abs(x[m]))
        centres.append(t[m][k])
        env.append(np.abs(x[m][k]))
    centres, env = np.array(centres), np.array(env)
    inside = (env > FLOOR) & (env < CEILING) & (centres < t_start + 0.6)
    inside &= (centres < PULSE[0]) | (centres > t_start)   # not during the pulse
    stop = np.flatnonzero(env >= CEILING)          # stop at the first window out of the linear range
    if stop.size:
        inside &= centres < centres[stop[0]]
    if inside.sum() < 3:
        raise RuntimeError(f"L_g = {L_g_pu} p.u.: {inside.sum()} windows in the linear range")
    sigma, _ = np.polyfit(centres[inside], np.log(env[inside]), 1)
    lo, hi = centres[inside][0] - 0.005, centres[inside][-1] + 0.005
    m = (t >= lo) & (t <= hi)
    tt, xx = t[m], x[m] * np.exp(-sigma * t[m])        # flatten the envelope before the spectrum
    n = 8 * tt.size
    f = np.fft.fftfreq(n, d=np.mean(np.diff(tt)))
    spectrum = np.abs(np.fft.fft((xx - xx.mean()) * np.hanning(tt.size), n))
    f_dq = f[np.argmax(spectrum)]
    return dict(L_g_pu=L_g_pu, L_g=L_g_pu * BASE.L, sigma=sigma, f_dq=abs(f_dq),
                f_stationary=f_dq + BASE.w / (2 * np.pi), t_fit=(lo, hi),
                env_max=float(env.max()), n_windows=int(inside.sum()))


def measure(L_m, freqs):
    """Y = -I inv(U) at the dq frequencies ``freqs``, injected behind ``L_m``."""
    source = model.ThreePhaseSourceWithSignalInjection(w_g=BASE.w, e_g=BASE.u)
    mdl, ctrl = system(L_m, source)
    ctrl.set_power_ref(0.0)
    simulate(mdl, ctrl, 1.0, 10)                 # settle at the operating point
    cfg = mi_grid.MeasurementCfg(abs_u_e=ABS_U_E, freqs=freqs)
    amplitudes = amplitude(freqs)
    task = _Task(cfg, mdl, ctrl)
    return np.array(run_frequency_sweep(task, list(zip(freqs, amplitudes)), cfg.multiprocess))


def amplitude(f):
    """Excitation amplitude [V]: motulator-impedance's default ramp (x1 to x5) over 2..900 Hz, in log f."""
    return ABS_U_E * (1.0 + 4.0 * np.log(f / 2.0) / np.log(450.0))


class _Task:
    """Picklable measurement at one frequency (motulator-impedance's own)."""

    def __init__(self, cfg, mdl, ctrl):
        self.cfg, self.mdl, self.ctrl = cfg, mdl, ctrl

    def __call__(self, excitation):
        return mi_grid._measure_at_frequency(self.cfg, deepcopy(self.mdl), deepcopy(self.ctrl), T_S,
                                             excitation)


def write_scan(path, freqs, Y, L_m, note):
    U_rms = float(BASE.u / np.sqrt(2))
    lines = [
        "# kind = admittance",
        "# frame = dq",
        "# f1_Hz = 50.0",
        "# open_loop_rhp_poles = 2",
        "# P_W = 0.0",
        "# Q_var = 0.0",
        f"# U_V = {U_rms!r}",
        "# count = 1",
        f"# source = motulator 0.18.0 + motulator-impedance 0.1.3, generate.py beside this file; {note}",
        "# model = RFPSC example plot_13kva_rfpsc_gfm.py, L filter; T_s = 500 us, R_a = 1.2 Z_b, P = 0",
        f"# base = u_b {BASE.u!r} V peak phase, i_b {BASE.i!r} A peak, Z_b {BASE.Z!r} Ohm, "
        f"L_b {BASE.L!r} H, w_b {BASE.w!r} rad/s",
        f"# L_f_H = {L_F!r}",
        f"# R_f_Ohm = {R_F!r}",
        f"# R_a_Ohm = {R_A!r}",
        f"# T_s_s = {T_S!r}",
        f"# L_measure_H = {L_m!r}  (grid inductance between the injecting source and the PCC)",
        "# convention = Y = i/v, i into the converter (= -motulator i_g), v the PCC voltage; "
        "dq real frame, d on the PCC voltage; Ydq = d i_d / d v_q (motulator-impedance's Y_qd)",
        "# open_loop_rhp_poles_note = converter unstable on a stiff bus (truth.csv, L_g = 0) with one "
        "growing oscillation: one complex pair in dq",
        "frequency_Hz," + ",".join(f"Y{n}_real [S],Y{n}_imag [S]" for n in ("dd", "dq", "qd", "qq")),
    ]
    for f, y in zip(freqs, Y):
        parts = [y[0, 0], y[0, 1], y[1, 0], y[1, 1]]
        lines.append(",".join([repr(float(f))] + [f"{float(v.real)!r},{float(v.imag)!r}" for v in parts]))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def main():
    with mp.Pool(2) as pool:
        cases = pool.map(truth_case, LG_PU)
    with open(HERE / "truth.csv", "w", newline="", encoding="utf-8") as fh:
        fh.write("# motulator 0.18.0 RFPSC example (L filter), T_s = 500 us, R_a = 1.2 Z_b, P = 0; "
                 "generate.py beside this file\n")
        fh.write(f"# L_b_H = {BASE.L!r}\n")
        fh.write("# growth_rate: slope of the log envelope of the current deviation after a "
                 "0.02 p.u. 5 ms power pulse; stable = growth_rate < 0\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["L_g_pu", "L_g [H]", "R_g [Ohm]", "stable", "growth_rate [1/s]",
                    "f_osc_dq [Hz]", "f_osc_stationary [Hz]", "fit_from [s]", "fit_to [s]", "envelope_max [pu]"])
        for c in cases:
            w.writerow([c["L_g_pu"], repr(float(c["L_g"])), 0.0, "yes" if c["sigma"] < 0 else "no",
                        f"{c['sigma']:.4g}", f"{c['f_dq']:.4g}", f"{c['f_stationary']:.4g}",
                        f"{c['t_fit'][0]:.4g}", f"{c['t_fit'][1]:.4g}", f"{c['env_max']:.3g}"])
            print(f"L_g = {c['L_g_pu']:5.3f} pu: sigma = {c['sigma']:9.2f} 1/s, f_dq = {c['f_dq']:7.1f} Hz, "
                  f"windows {c['n_windows']}, env max {c['env_max']:.3g}", flush=True)
    if "--truth-only" in sys.argv:
        return
    Y = measure(L_MEASURE, FREQS)
    write_scan(HERE / "scan.csv", FREQS, Y, L_MEASURE, "the scan")
    Yc = measure(L_CHECK, FREQS_CHECK)
    write_scan(HERE / "scan_check.csv", FREQS_CHECK, Yc, L_CHECK, "check: behind a different L_m")
    Ys = Y[np.searchsorted(FREQS, FREQS_CHECK)]
    rel = np.max(np.abs(Yc - Ys), axis=(1, 2)) / np.max(np.abs(Ys), axis=(1, 2))
    print("check scan vs scan, largest entry difference / largest entry:", np.round(rel, 4))


if __name__ == "__main__":
    main()
