"""tvadapt study: the gains rule against its closed form and an independently built loop, the spec's errors, a tiny study end to end."""

from __future__ import annotations

import io
import json
import subprocess
import sys
import warnings
from math import comb, factorial

import numpy as np
import pytest
from scipy.integrate import quad

import tvadapt
from tvadapt._errors import ScenarioError
from tvadapt.experiments.study import Axes, study
from tvadapt.experiments.study._design import VARIANTS, base_scenario, check_axes, parse_only, points, sub_studies
from tvadapt.experiments.study._gains import NoDesign, disturbance_gains, parameter_gains

# --- the gains rule ------------------------------------------------------------------------

def _moment_by_quadrature(j, k, N, Ts):
    """m_jk computed another way: quad of tau^j over each sample, times tau_n^(j-k), averaged over the interval."""
    total = 0.0
    for n in range(N):
        a = n * Ts
        integral, _ = quad(lambda t: t ** j, a, a + Ts, epsabs=0, epsrel=1e-13)
        total += (a ** (j - k) if j > k else 1.0) * integral / Ts
    return total / N


def _loop_matrix(inertia, kv, gam, N, Ts):
    """The averaged s-loop, built here without the rule's moment formula: state (s, D_0 .. D_{r-1}) with D the
    disturbance estimate as a polynomial re-centred at the current time, D(x) = sum_k D_k x^k.

    * s row: I s' = -Kv s - d_hat(now) = -Kv s - D(0).
    * free motion of D: re-centring about a later time moves D(x) to D(x + dt), so D' is the coefficient vector
      of dD/dx (numpy's Polynomial.deriv, not the (k+1) of the docstring).
    * the estimator: over sample n (tau_n = n Ts) with s held, each l_j of the polynomial about t0 grows by
      Gamma_j s int tau^j (scipy quad); its effect on D about tau_n is the polynomial sum_j dl_j tau^j re-expanded
      about tau_n (numpy Polynomial composition with x + tau_n), averaged over the N samples, per unit time.

    (It replaces a copy of tvadapt's ``loop_matrix`` line for line, which shared any error of the derivation.)
    Catches: the binomial feed-through C(j, k) of the rule dropped (``comb(j, k) * gam[j]`` -> ``gam[j]`` in
    ``disturbance_gains``) fails the pole test for r = 3, N > 1 (applied, seen to fail, reverted).
    """
    from numpy.polynomial import Polynomial

    r = len(gam)
    A = np.zeros((r + 1, r + 1))
    A[0, 0] = -kv / inertia
    if r:
        A[0, 1] = -1.0 / inertia  # D(0) = D_0
    for c in range(r):
        unit = np.zeros(r)
        unit[c] = 1.0
        d = Polynomial(unit).deriv().coef
        A[1:1 + d.shape[0], 1 + c] += d
    gain = np.zeros(r)
    for n in range(N):
        a = n * Ts
        step = Polynomial([g * quad(lambda t, j=j: t ** j, a, a + Ts, epsabs=0, epsrel=1e-13)[0] for j, g in enumerate(gam)])
        shifted = step(Polynomial([a, 1.0]))  # the same polynomial as a function of x = tau - tau_n
        gain[:shifted.coef.shape[0]] += shifted.coef
    A[1:, 0] = gain / (N * Ts)
    return A


@pytest.mark.parametrize("r", [1, 2, 3])
def test_one_sample_interval_closed_form(r):
    # T = Ts: every sample at tau = 0, so Gamma_k = (k+1) I C(r+1, k+2) w0^(k+2) / (k! Ts^k) and Kv = (r+1) I w0
    inertia, w0, Ts = 2.9, 100.0, 0.002
    kv, gam = disturbance_gains(inertia, w0, r, 1, Ts)
    assert kv == pytest.approx((r + 1) * inertia * w0, rel=1e-14)
    want = [(k + 1) * inertia * comb(r + 1, k + 2) * w0 ** (k + 2) / (factorial(k) * Ts ** k) for k in range(r)]
    np.testing.assert_allclose(gam, want, rtol=1e-12)  # a few roundings of the same products


def test_rule_gives_the_hand_made_scenarios_gains():
    # the gains written by hand in the study's base files (their comments derive them for T = Ts)
    from tvadapt.experiments.study import hand_made
    kv, gam = disturbance_gains(3.0, 80.0, 2, 1, 0.002)
    sc = hand_made("paper-single-link").control.gains
    assert [kv] == pytest.approx(sc.Kv, rel=1e-12)
    assert gam == pytest.approx(sc.gamma["d1"], rel=1e-12)
    kv, gam = disturbance_gains(2.9, 100.0, 3, 1, 0.002)
    sc = hand_made("paper-two-link").control.gains
    assert [kv] == pytest.approx(sc.Kv, rel=1e-12)
    assert gam == pytest.approx(sc.gamma["d1"], rel=1e-3)  # the file rounds 1.0875e14 to 5 digits


@pytest.mark.parametrize("r", [1, 2, 3])
@pytest.mark.parametrize("N", [1, 2, 5, 10])
def test_averaged_loop_has_its_poles_at_minus_w0(r, N):
    inertia, w0, Ts = 2.9, 100.0, 0.002
    kv, gam = disturbance_gains(inertia, w0, r, N, Ts)
    A = _loop_matrix(inertia, kv, gam, N, Ts)
    # characteristic polynomial vs (s + w0)^(r+1): coefficient-wise, relative to each coefficient's size;
    # 1e-9 allows for the quadrature (1e-13) and np.poly's eigenvalue route on a matrix whose entries span 1e14
    got = np.poly(A)
    want = np.array([comb(r + 1, k) * w0 ** k for k in range(r + 2)])
    np.testing.assert_allclose(got, want, rtol=1e-9)
    # and the roots: a root of multiplicity m moves by ~ (coefficient error)^(1/m); (1e-12)^(1/4) ~ 1e-3
    roots = np.roots(got)
    assert np.all(np.abs(roots + w0) < 3e-3 * w0), roots


def _sampled_monodromy(inertia, kv, gam, N, Ts):
    """The exact sampled linear loop over one interval, state (s, l_0 .. l_{r-1}): zero-order hold, the update
    integrated over each sample, then the recentre Taylor shift at the boundary (written here, not taken from tvadapt)."""
    r = len(gam)
    M = np.eye(r + 1)
    for n in range(N):
        tn = n * Ts
        A = np.eye(r + 1)
        A[0, 0] -= Ts * kv / inertia  # I s' = -Kv s_n - sum l_j tau_n^j over the sample
        for j in range(r):
            A[0, 1 + j] -= Ts * tn ** j / inertia
            A[1 + j, 0] += gam[j] * ((tn + Ts) ** (j + 1) - tn ** (j + 1)) / (j + 1)
        M = A @ M
    S = np.eye(r + 1)
    for k in range(r):
        for j in range(k, r):
            S[1 + k, 1 + j] = comb(j, k) * (N * Ts) ** (j - k)
    return S @ M


@pytest.mark.parametrize("r", [1, 2, 3])
@pytest.mark.parametrize("N", [1, 5])
def test_sampled_loop_tends_to_the_design(r, N):
    # the rule is the averaged (Ts -> 0 at fixed N) loop; the exact sampled loop's continuous equivalent
    # logm(M)/T must approach (s + w0)^(r+1) at first order in w0 Ts (zero-order hold is a first-order scheme)
    from scipy.linalg import logm
    inertia, w0 = 2.9, 100.0
    want = np.array([comb(r + 1, k) * w0 ** k for k in range(r + 2)])
    errs = []
    for Ts in (5e-4, 2.5e-4):
        kv, gam = disturbance_gains(inertia, w0, r, N, Ts)
        with warnings.catch_warnings():  # "logm result may be inaccurate, approximate err = 1e-11": far below the 1e-2 checked
            warnings.simplefilter("ignore", RuntimeWarning)
            L = logm(_sampled_monodromy(inertia, kv, gam, N, Ts)) / (N * Ts)
        errs.append(np.max(np.abs(np.real(np.poly(L)) / want - 1)))
    assert errs[1] < 4 * w0 * 2.5e-4, errs  # a first-order error, O(1) times w0 Ts = 0.025
    assert 0.4 < errs[1] / errs[0] < 0.6, errs  # halving Ts halves it


def test_no_design_when_the_interval_is_long():
    # w0 T = 10 with r = 3: solving the same triangular system directly needs a gain <= 0
    inertia, w0, Ts, N, r = 2.9, 100.0, 0.002, 50, 3
    with pytest.raises(NoDesign, match="no positive Gamma_l"):
        disturbance_gains(inertia, w0, r, N, Ts)
    M = np.array([[comb(j, k) * _moment_by_quadrature(j, k, N, Ts) if j >= k else 0.0 for j in range(r)] for k in range(r)])
    b = np.array([inertia * comb(r + 1, k + 2) * w0 ** (k + 2) / factorial(k) for k in range(r)])
    assert np.min(np.linalg.solve(M, b)) <= 0


def test_parameter_gains_equal_adaptation_rate():
    # Gamma_k1 <(tau Y1 + Y2/2)^2> = Gamma_k0 <Y1^2>, the mean over tau in [0, T) by quadrature, Y1 and Y2 constant
    y1, y2, T, g0 = 1.7, -0.6, 0.05, 20.0
    w2, _ = quad(lambda t: (t * y1 + 0.5 * y2) ** 2, 0, T)
    w2b, _ = quad(lambda t: (t * t * y1 + t * y2) ** 2, 0, T)  # W_2 = tau^2 Y1 + tau Y2
    got = parameter_gains(g0, y1 * y1, y1 * y2, y2 * y2, 3, T)
    assert got[0] == g0
    assert got[1] == pytest.approx(g0 * y1 * y1 / (w2 / T), rel=1e-12)
    assert got[2] == pytest.approx(g0 * y1 * y1 / (w2b / T), rel=1e-12)


def test_designs_set_every_list_to_its_order():
    # the factory ignores entries beyond the order and refuses short lists: the study sets them exactly
    for vname in ("single-link", "filling-arm"):
        v = VARIANTS[vname]
        sc = base_scenario(v)
        designs, none = points(v, sc, Axes(T_samples=(1, 20), orders=(1, 3), dist_orders=None))
        assert designs
        for d in designs:
            p, r = d["control.gains.order"][v.param], d["control.gains.disturbance_order"]
            assert len(d[f"control.gains.gamma.{v.param}"]) == p
            assert len(d[f"control.gains.sets.{v.param}"]["half_width"]) == p
            for a in range(len(v.inertia)):
                if r > 0:
                    assert len(d[f"control.gains.gamma.d{a + 1}"]) == r == len(d[f"control.gains.sets.d{a + 1}"]["centre"])
            # and the factory accepts the design (one-line errors otherwise)
            from tvadapt.controllers._build import build_design
            from tvadapt.scenarios._io import with_settings
            D = build_design(with_settings(sc, d), "taylor-adaptive")
            assert D.order_d == r and int(D.order_phi.max()) == p


# --- the study's definition: one-line errors ----------------------------------------------------

@pytest.mark.parametrize("axes, match", [
    (Axes(T_samples=(0, 5)), "T_samples .* whole numbers in 1..10000, got 0"),
    (Axes(T_samples=(1.5,)), "T_samples .* got 1.5"),
    (Axes(orders=(4,)), r"orders \(p\) entries must be whole numbers in 1..3, got 4"),
    (Axes(dist_orders=(-1,)), r"dist_orders \(r\) entries .* got -1"),
    (Axes(orders=(1, 1)), "repeated entries"),
    (Axes(rules=("recentre", "bogus")), "unknown boundary rule 'bogus'; allowed: recentre, hold, restart, smooth"),
    (Axes(T_samples=()), "must be a non-empty list"),
])
def test_bad_axes(axes, match):
    with pytest.raises(ScenarioError, match=match) as e:
        check_axes(axes)
    assert "\n" not in str(e.value)


def test_only_names():
    assert parse_only("two-link, filling-arm__hold") == ["two-link", "filling-arm__hold"]
    assert [s[0] for s in sub_studies("two-link-delay", Axes(rules=("hold", "restart")))] == ["two-link-delay__hold", "two-link-delay__restart"]
    with pytest.raises(ScenarioError, match="did you mean 'two-link'"):
        parse_only("two-lnk")
    with pytest.raises(ScenarioError, match="r = 0 is only"):
        study("unused", only="two-link", axes=Axes(dist_orders=(0,)), log=io.StringIO())


def test_cli_bad_input_one_line(tmp_path):
    for args in (["--only", "bogus"], ["--workers", "0"], ["--set", "loop.durashun=1", "--only", "two-link"]):
        p = subprocess.run([sys.executable, "-m", "tvadapt._cli", "study", *args, "--out", str(tmp_path / "x")],
                           capture_output=True, text=True, timeout=120)
        assert p.returncode == 2, p.stderr
        assert p.stderr.count("\n") == 1 and p.stderr.startswith("tvadapt: error: "), p.stderr


def test_sweep_points_must_share_keys():
    with pytest.raises(ScenarioError, match=r"points\[1\]: every point must set the same"):
        tvadapt.sweep("paper-single-link", points=[{"loop.delay": 0}, {"loop.Ts": 0.001}], out="unused")


# --- a tiny study, end to end ---------------------------------------------------------------------

def test_tiny_study_end_to_end(tmp_path):
    out = tmp_path / "study"
    axes = Axes(T_samples=(1, 5), orders=(2,), dist_orders=(1, 2), rules=("recentre", "smooth"))
    settings = {"loop.duration": 1.5, "loop.settle_time": 0.5}
    log = io.StringIO()
    man = study(out, only="single-link", workers=1, settings=settings, axes=axes, log=log)
    done = [e for e in man["sweeps"] if e["status"] == "done"]
    assert [e["name"] for e in done][0] == "single-link__recentre"
    assert done[0]["runs"] == 4 and done[0]["statuses"] == {"ok": 4}
    from tvadapt.engine._pack import Reset
    smooth = next(e for e in man["sweeps"] if e["rule"] == "smooth")
    assert smooth["status"] == ("done" if "smooth" in tuple(Reset) else "skipped")
    for f in ("study.json", "summary.md", "single-link__recentre/sweep.json", "single-link__recentre/runs.csv"):
        assert (out / f).is_file(), f
    assert json.loads((out / "study.json").read_text())["maps"] == man["maps"]
    for fn in man["maps"]:
        assert (out / "figures" / fn).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "single-link__peak_error_settled.png" in man["maps"] and "single-link__p_r_best_T.png" in man["maps"]
    text = (out / "summary.md").read_text()
    assert "## single-link" in text and "figures/single-link__peak_error_settled.png" in text

    # a cell of the table is the run a user gets by setting the same keys (bitwise: same loop, same inputs)
    from tvadapt.experiments.sweep._driver import read_table
    frame = read_table(out / "single-link__recentre")
    row = frame.iloc[0]
    v = VARIANTS["single-link"]
    sc = base_scenario(v, settings)
    d = next(p for p in points(v, sc, axes)[0] if p["control.gains.interval"] == row["control.gains.interval"]
             and p["control.gains.disturbance_order"] == row["control.gains.disturbance_order"])
    from tvadapt.scenarios._io import with_settings
    direct = tvadapt.simulate(with_settings(sc, {**d, "control.gains.reset": "recentre"}), "taylor-adaptive", progress=False)
    assert direct.metrics()["peak_error_settled"][0] == row["peak_error_settled_joint1"]

    # resumable: a second call runs nothing and keeps the table
    before = (out / "single-link__recentre" / "runs.csv").read_bytes()
    log2 = io.StringIO()
    study(out, only="single-link", workers=1, settings=settings, axes=axes, log=log2)
    assert "4 runs, 4 already done, 0 to run" in log2.getvalue()
    assert (out / "single-link__recentre" / "runs.csv").read_bytes() == before


def test_sweep_points_expand_and_check():
    from tvadapt.experiments.study import hand_made
    from tvadapt.experiments.sweep._spec import SweepSpec, check_values, expand
    from tvadapt.scenarios._schema import to_dict
    base = to_dict(hand_made("paper-single-link"))  # r = 2: two disturbance gains
    assert "points" not in SweepSpec(base=base, grid={"loop.delay": [0, 1]}).definition()  # old manifests unchanged
    pts = [{"control.gains.interval": 0.002, "control.gains.gamma.d1": [1.0, 2.0]},
           {"control.gains.interval": 0.004, "control.gains.gamma.d1": [3.0, 4.0]}]
    spec = SweepSpec(base=base, grid={"loop.delay": [0, 1]}, points=pts, controllers=("taylor-adaptive",))
    assert spec.keys == ["loop.delay", "control.gains.interval", "control.gains.gamma.d1"]
    runs = expand(spec)
    assert [(r.params["loop.delay"], r.params["control.gains.interval"]) for r in runs] == [(0, 0.002), (0, 0.004), (1, 0.002), (1, 0.004)]
    assert runs[3].data["control"]["gains"]["gamma"]["d1"] == [3.0, 4.0]
    check_values(spec)
    bad = SweepSpec(base=base, points=[{"control.gains.interval": 0.003}], controllers=("taylor-adaptive",))
    with pytest.raises(ScenarioError, match=r"^--point control.gains.interval=0.003: .*interval.*whole number") as e:
        check_values(bad)
    assert "\n" not in str(e.value)
