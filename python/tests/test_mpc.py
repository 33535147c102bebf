"""`tremor_mpc.Mpc` stepped from Python: a hand-written Euler loop of the forearm model holding a
pose under tremor, and its errors."""

import numpy as np
import pytest
import tremor_mpc

POSE = np.array([-0.1, 0.3, 0.0, 0.0])
DT = 0.002


def tremor(t):
    """A 5 Hz tremor torque on both axes [N m]."""
    return np.array([0.3 * np.sin(2 * np.pi * 5.0 * t), 0.5 * np.sin(2 * np.pi * 5.0 * t + 1.0)])


def simulate(controller, steps=1000):
    """Explicit Euler on the forearm model at 2 ms; returns the states."""
    model = tremor_mpc.Model("forearm")
    x = POSE.copy()
    xs = []
    for k in range(steps):
        t = k * DT
        u = controller(x)
        qdd = model.eval(x, u, tremor(t))["qdd"]
        x = x + DT * np.concatenate([x[2:], qdd])
        xs.append(x)
    return np.array(xs)


def test_mpc_holds_the_pose_under_tremor():
    model = tremor_mpc.Model("forearm")

    def gravity(x):
        """The device torque that balances gravity at the current pose: the tremor moves the
        hand as if it were weightless."""
        ev = model.eval(np.concatenate([x[:2], [0.0, 0.0]]))
        return np.linalg.solve(ev["B"], ev["bias"])

    passive = simulate(gravity)

    mpc = tremor_mpc.Mpc("forearm", dt=DT)
    assert mpc.horizon == 20 and mpc.dt == DT

    def step(x):
        mpc.prepare(x, POSE)
        return mpc.feedback(x)

    held = simulate(step)
    after = slice(250, None)  # past the first 0.5 s
    err_passive = np.sqrt(np.mean((passive[after, :2] - POSE[:2]) ** 2, axis=0))
    err_mpc = np.sqrt(np.mean((held[after, :2] - POSE[:2]) ** 2, axis=0))
    assert np.all(err_mpc < 0.2 * err_passive), (err_mpc, err_passive)
    assert np.max(np.abs(held[:, :2] - POSE[:2])) < 0.03
    s = mpc.stats()
    assert s["steps"] == 1000 and s["qp_failures"] == 0 and s["fallbacks"] == 0
    assert s["linearizations"] == 200  # every 5 steps
    assert s["solve_times_us"].shape == (1000,)
    assert s["feedback_time_us"]["median"] > 0
    last = mpc.last_step()
    assert last["status"] == "solved" and not last["fallback"]


def test_torques_stay_inside_the_limits():
    mpc = tremor_mpc.Mpc("forearm", u_min=[-0.5, -0.5], u_max=[0.5, 0.5])
    far = np.array([0.3, -0.9, 0.0, 0.0])
    mpc.prepare(far, POSE)
    u = mpc.feedback(far)
    assert np.all(u <= 0.5) and np.all(u >= -0.5)


def test_settings_are_the_scenario_keys():
    ref = np.tile(POSE, (11, 1))
    mpc = tremor_mpc.Mpc(tremor_mpc.Model("tawe"), horizon=10, solver="riccati", q=[1, 1, 0, 0])
    mpc.prepare(POSE, ref, np.zeros((10, 2)))
    assert mpc.feedback(POSE).shape == (2,)
    assert mpc.stats()["solver"] == "riccati-ipm"


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"horizn": 10}, "unknown field `horizn`"),
        ({"horizon": 0}, r"`mpc.horizon` = 0 is outside the allowed range \[1, 200\]"),
        ({"dt": 1.0}, r"`dt` = 1.0 is outside the allowed range \[0.0001, 0.1\]"),
        ({"solver": "osqp"}, "unknown variant `osqp`"),
        ({"q": [1.0, 2.0]}, "invalid length 2"),
    ],
)
def test_bad_settings_raise(kwargs, message):
    with pytest.raises(ValueError, match=message):
        tremor_mpc.Mpc("forearm", **kwargs)


def test_bad_steps_raise_and_the_controller_goes_on():
    mpc = tremor_mpc.Mpc("forearm")
    with pytest.raises(ValueError, match=r"x_ref: expected shape \(4,\) or \(21, 4\)"):
        mpc.prepare(POSE, np.zeros((5, 4)))
    with pytest.raises(ValueError, match=r"h_pred: expected shape \(2,\) or \(20, 2\)"):
        mpc.prepare(POSE, POSE, np.zeros((20, 3)))
    with pytest.raises(ValueError, match="non-finite reference"):
        mpc.prepare(POSE, np.full(4, np.nan))
    with pytest.raises(ValueError, match="x: expected 4 numbers"):
        mpc.feedback([0.0, 0.0])
    with pytest.raises(TypeError, match="x_pred"):
        mpc.prepare("abc", POSE)
    mpc.prepare(POSE, POSE)
    # A NaN measurement is a sensor fault, not misuse: the Rust MPC holds and counts it.
    u = mpc.feedback([np.nan, 0.0, 0.0, 0.0])
    assert np.all(np.isfinite(u)) and mpc.last_step()["fallback"]
    mpc.prepare(POSE, POSE)
    assert np.all(np.isfinite(mpc.feedback(POSE))) and not mpc.last_step()["fallback"]
    assert mpc.stats()["fallbacks"] == 1
    with pytest.raises(TypeError, match="model"):
        tremor_mpc.Mpc(3)
