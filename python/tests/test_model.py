"""`tremor_mpc.Model` against `tremor-mpc model eval` / `model info`, and its Jacobians against
finite differences."""

import json
import re

import numpy as np
import pytest
import tremor_mpc

POINTS = [
    ("forearm", [-0.1, 0.2, 0.0, 0.5], [0.5, -1.0], [0.0, 0.1]),
    ("forearm", [0.3, -0.9, 1.5, -2.0], [0.0, 0.0], [0.2, -0.3]),
    ("tawe", [-0.1, 0.2, 0.0, 0.5], [0.5, -1.0], [0.0, 0.1]),
    ("tawe", [-0.5, 0.8, -1.0, 0.3], [1.0, 2.0], [0.0, 0.0]),
]


def _csv(v):
    return ",".join(repr(float(x)) for x in v)


@pytest.mark.parametrize("name, state, u, h", POINTS)
def test_eval_equals_model_eval(cli, name, state, u, h):
    out = cli("model", "eval", "--model", name, "--state", _csv(state), "--input", _csv(u),
              "--human", _csv(h))
    expected = json.loads(out.stdout)
    got = tremor_mpc.Model(name).eval(state, u, h)
    assert list(got) == list(expected)
    for key, value in expected.items():
        if isinstance(value, (str, list)) and key in ("model", "coordinates"):
            assert got[key] == value, key
        else:
            np.testing.assert_array_equal(np.asarray(got[key]), np.asarray(value), err_msg=key)


@pytest.mark.parametrize("name", ["forearm", "tawe"])
def test_linearize_matches_finite_differences(name):
    model = tremor_mpc.Model(name)
    x, u, h = np.array([-0.2, 0.4, 0.3, -0.6]), np.array([0.4, -0.2]), np.array([0.1, 0.05])

    def f(x, u, h):
        qdd = model.eval(x, u, h)["qdd"]
        return np.concatenate([x[2:], qdd])

    lin = model.linearize(x, u, h)
    np.testing.assert_allclose(lin["f"], f(x, u, h), rtol=1e-12, atol=1e-12)
    eps = 1e-6
    for mat, arg, n in (("A", 0, 4), ("B", 1, 2), ("E", 2, 2)):
        cols = []
        for j in range(n):
            args_p, args_m = [x.copy(), u.copy(), h.copy()], [x.copy(), u.copy(), h.copy()]
            args_p[arg][j] += eps
            args_m[arg][j] -= eps
            cols.append((f(*args_p) - f(*args_m)) / (2 * eps))
        np.testing.assert_allclose(lin[mat], np.array(cols).T, rtol=1e-5, atol=1e-5, err_msg=mat)


@pytest.mark.parametrize("name", ["forearm", "tawe"])
def test_info_matches_model_info(cli, name):
    info = tremor_mpc.Model(name).info()
    text = cli("model", "info", "--model", name).stdout
    origin = info["origin"]
    np.testing.assert_array_equal(origin["M"], tremor_mpc.Model(name).eval([0, 0, 0, 0])["M"])
    bias = re.search(r"gravity bias = \[(\S+), (\S+)\] N m", text).groups()
    assert bias == tuple(f"{b:.5f}" for b in origin["bias"])
    hold = re.search(r"holds the origin against gravity: \[(\S+), (\S+)\]", text).groups()
    assert hold == tuple(f"{v:.4f}" for v in info["hold_input"])
    # The hold input balances gravity at the origin: no acceleration.
    qdd = tremor_mpc.Model(name).eval([0, 0, 0, 0], info["hold_input"])["qdd"]
    np.testing.assert_allclose(qdd, 0.0, atol=1e-9)
    # At the equilibrium the model is at rest with no input; its modes are stable.
    eq = info["equilibrium"]
    np.testing.assert_allclose(eq["qdd"], 0.0, atol=1e-8)
    assert np.all(eq["eigenvalues"].real < 0)
    assert info["params"]["hand_mass"] > 0 and info["limits"]["fe"] == [-1.31, 1.31]


def test_equilibrium_failure_is_reported_not_raised():
    info = tremor_mpc.Model("tawe", params="controller").info()
    assert info["equilibrium"].startswith("not found: equilibrium search did not converge")


def test_state_out_of_range_raises_the_cli_message(cli):
    proc = cli("model", "eval", "--model", "tawe", "--state", "2,0,0,0", check=False)
    with pytest.raises(ValueError) as err:
        tremor_mpc.Model("tawe").eval([2.0, 0.0, 0.0, 0.0])
    assert proc.returncode != 0
    assert str(err.value) == "RUD = 2 rad is outside the model's range [-1.5707963267948966, 1.5707963267948966] rad"
    assert str(err.value) in proc.stderr


def test_non_finite_state_raises():
    with pytest.raises(ValueError, match="non-finite value in state"):
        tremor_mpc.Model().eval([0.0, float("nan"), 0.0, 0.0])


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: tremor_mpc.Model("elbow"), "unknown variant `elbow`"),
        (lambda: tremor_mpc.Model("forearm", params="controller"), "hand.mass"),
        (lambda: tremor_mpc.Model().eval([0.0, 0.0, 0.0]), r"state: expected 4 numbers"),
        (lambda: tremor_mpc.Model().eval([0.0] * 4, input=[1.0]), r"input: expected 2 numbers"),
        (lambda: tremor_mpc.Model().eval("abc"), "state"),
    ],
)
def test_bad_arguments_raise(call, message):
    with pytest.raises((ValueError, TypeError), match=message):
        call()
