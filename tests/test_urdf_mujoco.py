"""The MuJoCo plant from the Panda's own URDF (tvadapt.models._urdf_mujoco): MuJoCo's mj_rne and mj_fullM on the same
URDF against tvadapt's recursion, and panda-pick-place closed on it.

MuJoCo reads the URDF with its own parser, puts each inertia in principal axes and computes with its own
algorithms: an independent reference. Tolerance 1e-10 relative to the largest entry, as against Pinocchio
(tests/test_urdf_chain.py: round-off of two double-precision recursions, measured 4e-14 here).
"""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

import tvadapt
from conftest import shortened
from tvadapt._errors import ScenarioError
from tvadapt.scenarios._io import with_settings

mujoco = pytest.importorskip("mujoco")
try:
    from tvadapt.models import get_model
    ARM = get_model("panda")
except ScenarioError as exc:  # pragma: no cover - without the urdf extra
    pytest.skip(str(exc), allow_module_level=True)
from tvadapt.models._urdf_mujoco import PAYLOAD_LINK, mujoco_urdf  # noqa: E402
from tvadapt.simulation._mujoco import FROM_URDF, load_from_urdf  # noqa: E402

REL = 1e-10
MJ = {"plant.simulator": "mujoco", "plant.mjcf": FROM_URDF, "plant.mujoco_bodies": {PAYLOAD_LINK: "m_p"}}


def _close(got, want, what):
    err = np.abs(np.asarray(got) - want).max() / max(np.abs(want).max(), 1e-300)
    assert err < REL, f"{what}: relative error {err:.3g}"


def test_the_file_is_the_urdf_without_meshes_with_the_fingers_fixed_and_the_payload_a_body():
    root = ET.parse(str(mujoco_urdf(ARM))).getroot()
    assert not root.findall(".//visual") and not root.findall(".//collision") and not root.findall(".//mesh")
    moving = [j.get("name") for j in root.findall("joint") if j.get("type") != "fixed"]
    assert tuple(moving) == ARM.joint_names
    m = load_from_urdf(ARM)
    assert (m.nq, m.nv) == (7, 7) and m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, PAYLOAD_LINK)
    assert b > 0 and m.body_mass[b] == 1.0
    np.testing.assert_allclose(np.sort(m.body_inertia[b]), np.sort(ARM.payload.inertia_per_kg), rtol=1e-12)
    with pytest.raises(ScenarioError, match="from-urdf.*needs a plant model read from a URDF"):
        load_from_urdf(get_model("two-link"))


@pytest.mark.parametrize("mp", [0.0, 2.5])
def test_mujoco_rne_and_full_M_equal_the_recursion(mp, rng):
    """mj_fullM = M(q, phi), mj_rne with qacc = ddq equals M ddq + C dq + g, its bias term at dq = 0 equals g, for
    the payload's mass set the way the plant sets it (mass, inertia per kg scaled, mj_setConst)."""
    m = load_from_urdf(ARM)
    d = mujoco.MjData(m)
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, PAYLOAD_LINK)
    m.body_inertia[b] = m.body_inertia[b] * mp
    m.body_mass[b] = mp
    mujoco.mj_setConst(m, mujoco.MjData(m))
    phi = ARM.parameters_of([mp])
    lo, hi = ARM.position_limits[:, 0], ARM.position_limits[:, 1]
    tau = np.empty(7)
    for _ in range(100):
        q, dq, ddq = rng.uniform(lo, hi), rng.normal(0, 2, 7), rng.normal(0, 5, 7)
        d.qpos[:], d.qvel[:] = q, dq
        mujoco.mj_forward(m, d)
        M = np.zeros((7, 7))
        mujoco.mj_fullM(m, d, M)
        _close(ARM.mass_matrix(q, phi), M, f"m_p = {mp}: M")
        d.qacc[:] = ddq  # (mj_forward wrote its own)
        mujoco.mj_rne(m, d, 1, tau)
        _close(ARM.regressor(q, dq, dq, ddq) @ phi, tau, f"m_p = {mp}: Y1(q, dq, dq, ddq) phi")
        _close(ARM.mass_matrix(q, phi) @ ddq + ARM.coriolis_matrix(q, dq, phi) @ dq + ARM.gravity(q, phi), tau,
               f"m_p = {mp}: M ddq + C dq + g")
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        _close(ARM.gravity(q, phi), d.qfrc_bias, f"m_p = {mp}: g")


def test_panda_pick_place_closes_on_the_mujoco_plant():
    """A grasp on both plants: the payload's 2.5 kg ramp in over 0.2-0.4 s while the arm holds its pose, pd-ff (whose
    torque does not depend on estimates), Coulomb friction off (MuJoCo's is a frictionloss constraint, not sgn).
    The plants then integrate the same dynamics (1e-14, above) with the same RK4 step: before the grasp their joint
    paths agree to round-off (1e-12 rad); during it MuJoCo holds the mass at each 1 ms step's midpoint where tvadapt's
    RK4 samples it at its stages, a relative difference of the order of the step over the ramp (1 ms / 0.2 s), so
    they agree to 1% of the payload's effect on the path (which is itself over 1e-4 rad)."""
    grasp = {"plant.physical.m_p": {"offset": 0.0, "ramps": [{"start": 0.2, "duration": 0.2, "change": 2.5}]},
             "plant.coulomb": [0.0] * 7}
    sc = with_settings(shortened("panda-pick-place", duration=0.6, settle=0.0), grasp)
    light = {"plant.physical.m_p": {"offset": 0.0}}
    rb, rm = tvadapt.simulate(sc, "pd-ff"), tvadapt.simulate(with_settings(sc, MJ), "pd-ff")
    rbl, rml = tvadapt.simulate(with_settings(sc, light), "pd-ff"), tvadapt.simulate(with_settings(sc, {**MJ, **light}), "pd-ff")
    assert rm.status == "ok" and rm.extra["simulator"] == "mujoco" and rm.extra["mujoco_integrator"] == "RK4"
    before = rb.t < 0.2
    assert np.abs(rm.q[before] - rb.q[before]).max() < 1e-12
    effect_b, effect_m = rb.q - rbl.q, rm.q - rml.q
    assert np.abs(effect_b).max() > 1e-4
    assert np.abs(effect_m - effect_b).max() < 0.01 * np.abs(effect_b).max()
    assert np.abs(rm.q - rb.q).max() < 0.01 * np.abs(effect_b).max()
