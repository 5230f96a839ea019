"""One robot, three descriptions: the filling arm from the symbolic chain builder (tvadapt.models.symbolic),
from its URDF through Pinocchio and from its MJCF through MuJoCo give the same M, C dq and g.

300 random states, payload masses from 0 to 3 kg (changed every 50 states), tolerance 1e-9
(quantities O(1..100): ~1e-11 relative, well above the libraries' round-off, far below any
modelling difference, which would show at 1e-3)."""

import numpy as np
import pytest

pytest.importorskip("sympy")
mujoco = pytest.importorskip("mujoco")
pytest.importorskip("pinocchio")

from tvadapt.models import get_model  # noqa: E402
from tvadapt.models._urdf import load  # noqa: E402
from tvadapt.simulation._mujoco import dynamics_terms, load_mjcf  # noqa: E402

TOL = 1e-9


def test_symbolic_urdf_and_mjcf_filling_arm_agree():
    sym = get_model("filling-arm")
    assert sym.physical_names == ("m_p",)
    urdf = load("filling-arm", {"payload": "m_p"})
    m = load_mjcf("filling-arm")
    d = mujoco.MjData(m)
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "payload")
    rng = np.random.default_rng(7)
    worst = 0.0
    for k in range(300):
        if k % 50 == 0:
            mp = rng.uniform(0.0, 3.0)
            m.body_mass[b] = mp
            m.body_inertia[b] = 0.001 * mp
            mujoco.mj_setConst(m, mujoco.MjData(m))
            phi_sym = sym.phi0 + sym.phi_B @ np.array([mp])
        q, dq = rng.uniform(-np.pi, np.pi, 3), rng.normal(0.0, 3.0, 3)
        Ms, Cs, gs = sym.mass_matrix(q, phi_sym), sym.coriolis_matrix(q, dq, phi_sym) @ dq, sym.gravity(q, phi_sym)
        Mp, Cp, gp = urdf.pinocchio_terms(q, dq, [mp])
        Mm, Cm, gm = dynamics_terms(m, d, q, dq)
        for a, bb, c in ((Ms, Mp, Mm), (Cs, Cp @ dq, Cm), (gs, gp, gm)):  # symbolic, Pinocchio, MuJoCo
            worst = max(worst, np.abs(a - bb).max(), np.abs(a - c).max(), np.abs(bb - c).max())
        # the full Christoffel matrices too, symbolic against Pinocchio
        assert np.abs(sym.coriolis_matrix(q, dq, phi_sym) - Cp).max() < TOL
    assert worst < TOL, worst
