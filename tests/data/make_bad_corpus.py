"""Writes tests/data/bad/*.toml: paper-single-link with one defect each, and the exact message it must give
(hand-written below, first line of each file). Run from the repository root: python tests/data/make_bad_corpus.py"""
# ruff: noqa: E501  (each case is one line: the edit and its exact message side by side)
import sys
from pathlib import Path

sys.path.insert(0, "src")
from tvadapt.scenarios import builtin_text  # noqa: E402

base = builtin_text("paper-single-link")
def rep(a, b):
    def f(t):
        assert a in t, a
        return t.replace(a, b, 1)
    return f
CASES = [
 ("unknown_key", rep("[control]\n", "[control]\njoint = [0]\n"), "control: unknown key 'joint' (did you mean 'joints'?); allowed: design_model, design_urdf, desired, gains, joints, motion, open_loop_torque"),
 ("toml_syntax", rep("[loop]", "[loop"), None),
 ("wrong_type", rep("Ts = 0.002", 'Ts = "fast"'), "loop.Ts: must be a number, got 'fast'"),
 ("not_finite", rep("Ts = 0.002", "Ts = nan"), "loop.Ts: must be finite, got nan"),
 ("negative_gain", rep("Kv = [720.0]", "Kv = [-720.0]"), "control.gains.Kv[0]: must be > 0 (a positive definite diagonal gain), got -720.0"),
 ("eps_range", rep("eps = 0.1", "eps = 1.0"), "control.gains.eps: must satisfy 0 < eps < 1, got 1.0"),
 ("q_exponent", rep("q_exponent = 8.0", "q_exponent = 1.5"), "control.gains.q_exponent: must be >= 2, got 1.5"),
 ("interval_not_whole", rep("interval = 0.002 ", "interval = 0.003 "), "control.gains.interval: T must be a whole number (>= 1) of control periods 0.002 s, got 0.003 s"),
 ("negative_inertia", rep("offset = 3.0", "offset = -3.0"), "plant.parameters: the mass matrix is not positive definite at t = 0 s (inertias must be positive)"),
 ("initial_outside_set", rep("[control.gains.gamma]", "initial = { I = [9.0] }\n[control.gains.gamma]"), "control.gains.initial: the initial estimates of group k0 lie outside their projection set (P = 2.2e+04 > 1)"),
 ("hostile_expression", rep("[plant.parameters.I]        # kg m^2: 3 + 1.5 sin(2 pi 2 t)\noffset = 3.0\namplitude = [1.5]\nfrequency = [2.0]", "[plant.parameters]\nI = \"__import__('os').system('touch pwned')\""), "plant.parameters.I: only calls of sin, cos, exp, tanh, sqrt, log by name are allowed"),
 ("huge_exponent", rep("[plant.parameters.I]        # kg m^2: 3 + 1.5 sin(2 pi 2 t)\noffset = 3.0\namplitude = [1.5]\nfrequency = [2.0]", "[plant.parameters]\nI = \"3 + 9**9**9\""), "plant.parameters.I: exponent 9 too large (|exponent| <= 8)"),
 ("expression_domain", rep("[[control.desired]]         # rad: 0.5 sin(pi t)\namplitude = [0.5]\nfrequency = [0.5]", "desired = [\"0.5*sqrt(t - 1)\"]"), "control.desired[0]: the argument of sqrt must be > 0 over the run; it is not at t = 0 s"),
 ("unknown_controller", rep('controller = "taylor-adaptive"', 'controller = "mpc"'), "controller: unknown name 'mpc'; allowed: taylor-adaptive, robust, slotine-li, slotine-li-bias, pd-ff, slotine-li-bias-rate"),
 ("bool_for_int", rep("[loop]\n", "[loop]\ndelay = true\n"), "loop.delay: must be an integer, got True"),
 ("float_for_int", rep("[loop]\n", "[loop]\ndelay = 1.5\n"), "loop.delay: must be an integer, got 1.5"),
 ("length_mismatch", rep("amplitude = [1.5]", "amplitude = [1.5, 1.0]"), "plant.parameters.I: amplitude, frequency (and phase, if given) must have the same length"),
 ("negative_friction", rep("viscous = [0.01]", "viscous = [-0.01]"), "plant.viscous[0]: must be >= 0, got -0.01"),
 ("wrong_count", rep("q0 = [0.0]", "q0 = [0.0, 0.0]"), "plant.q0: needs 1 entries (one per joint), got 2"),
 ("substep_not_whole", rep("substep = 0.0005", "substep = 0.0003"), "loop.substep: Ts/substep must be a whole number, got 6.66667"),
 ("too_short", rep("duration = 10.0", "duration = 0.001"), "loop.duration: must be at least one control period (0.002 s), got 0.001"),
 ("too_long", rep("duration = 10.0", "duration = 1e9"), "loop.duration: 1e+09 s is 5e+11 control periods; at most 5e+07"),
 ("negative_seed", rep("seed = 0", "seed = -1"), "seed: must be an integer >= 0, got -1"),
 ("not_a_table", lambda t: rep("seed = 0\n", "seed = 0\ncontrollers = { robust = 3 }\n")(t[:t.index("[controllers.robust]")]), "controllers.robust: must be a table, got int"),
 ("negative_half_width", rep("fv1 = { centre = [0.0], half_width = [1.0] }", "fv1 = { centre = [0.0], half_width = [-1.0] }"), "control.gains.sets.fv1.half_width[0]: must be > 0, got -1.0"),
 ("missing_gamma", rep("d1 = [57600.0, 1.536e9]", ""), "control.gains.gamma.d1: needs a gain for coefficient 0 (a list indexed by order); `tvadapt design missing_gamma.toml --out missing_gamma-designed.toml` designs the controllers' gains from the plant and the motion (docs/design.md)"),
 ("bad_reset", rep('reset = "recentre"', 'reset = "sometimes"'), "control.gains.reset: must be one of recentre, hold, restart, smooth, got 'sometimes'"),
 ("bad_override", rep('friction_sign = "dq"', 'friction_sign = "dq"\nKvv = [1.0]'), "controllers.robust: unknown key 'Kvv' (did you mean 'Kv'?); allowed: Kv, Lambda, boundary_layer, derivative_bound, disturbance_bound, disturbance_derivative_bound, disturbance_order, eps, friction, friction_sign, gamma, initial, interval, lookahead, nominal, order, parameter_error, parameter_rate, prediction, q_exponent, reset, residue, residue_window, robust, sets"),
 ("zero_duration", rep("duration = 10.0", "duration = 0.0"), "loop.duration: must be > 0, got 0.0"),
]
d = Path("tests/data/bad")
for name, f, msg in CASES:
    text = f(base)
    if msg is None:
        msg = "not valid TOML: Expected ']' at the end of a table declaration (at line 24, column 6)"
    (d / f"{name}.toml").write_text(f"# expect: {name}.toml: {msg}\n" + text)
(d / "not_utf8.toml").write_bytes(b"# expect: not_utf8.toml: not a text file (scenario files are UTF-8 TOML)\nname = \"\xff\xfe\"\n")
