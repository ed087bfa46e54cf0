"""Simulation from Python: a closed-loop slew with a Python PD controller
that settles and equals the built-in PD controller's run, exceptions from
the controller, and the MCAP log read back with read_log."""

from __future__ import annotations

import numpy as np
import pytest
from test_model import two_panels  # noqa: F401  (fixture)

import dasfa

KP, KD = 60.0, 240.0  # N m / rad, N m s / rad (core inertia ~300 kg m^2)
YAW0 = 10.0  # deg, initial attitude error about z


def pd(t: float, y: np.ndarray) -> np.ndarray:
    """The built-in controller's law toward the identity attitude (sim/control.rs docs)."""
    q, w = y[:4], y[4:]
    e = (-2.0 if q[0] < 0 else 2.0) * q[1:]
    return -KP * e - KD * w


def attitude_error_deg(quaternion: np.ndarray) -> np.ndarray:
    """Rotation angle of q_NB from the identity, degrees."""
    return np.degrees(2.0 * np.arccos(np.clip(np.abs(quaternion[:, 0]), 0.0, 1.0)))


SCEN = dict(
    duration=40.0,
    log_interval=0.1,
    integrator={"method": "dopri5", "rtol": 1e-9, "atol": 1e-11},
    initial={"euler_deg": [YAW0, 0.0, 0.0], "rate_deg_s": [0.0, 0.0, 0.0]},
)


def test_python_pd_slew_settles_and_equals_the_built_in_controller(two_panels, tmp_path):  # noqa: F811
    _, _, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    calls = []

    def controller(t, y):
        calls.append(t)
        assert y.shape == (7,) and y.dtype == np.float64
        return pd(t, y)

    h = 0.01
    res = model.simulate(controller=controller, control_interval=h, log=tmp_path / "py.mcap", **SCEN)
    ref = model.simulate(controller={"kp": KP, "kd": KD, "target_quaternion": [1.0, 0.0, 0.0, 0.0]}, **SCEN)
    t = res["t"]
    assert t.shape == (401,) and t[-1] == pytest.approx(40.0) and np.all(np.diff(t) > 0)
    np.testing.assert_allclose(t, ref["t"], rtol=0, atol=1e-12)
    # the controller is called every h s, from t = 0 to the end
    assert len(calls) == 4001 and calls[0] == 0.0 and calls[1] == pytest.approx(h)
    err = attitude_error_deg(res["quaternion"])
    assert err[0] == pytest.approx(YAW0, rel=1e-9)
    assert err[-1] < 0.01 and np.abs(res["omega"][-1]).max() < 1e-4  # settled
    # the sampled (zero-order hold, h = 10 ms) loop follows the continuous one
    np.testing.assert_allclose(res["quaternion"], ref["quaternion"], atol=2e-4)
    np.testing.assert_allclose(res["omega"], ref["omega"], atol=2e-4 * np.abs(ref["omega"]).max() * 50)
    assert np.abs(attitude_error_deg(ref["quaternion"])[-1] - err[-1]) < 1e-3
    # the torque held at each log time is the controller's output there
    y = np.hstack([res["quaternion"], res["omega"]])
    np.testing.assert_allclose(res["control_torque"], np.array([pd(0.0, r) for r in y]), rtol=1e-12, atol=1e-12)
    # the free hinge and the modes are logged
    assert res["hinge_angle:panel_a"].shape == (401,)
    assert res["eta:panel_a"].shape[0] == 401


def test_python_controller_equals_the_sampled_built_in_pd(two_panels):  # noqa: F811
    """The Python callable and the built-in PD sampled at the same interval
    drive the core's one loop: the same log to 1e-12."""
    _, _, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    h = 0.05
    scen = dict(SCEN, duration=10.0)
    res = model.simulate(controller=pd, control_interval=h, **scen)
    builtin = {"kp": KP, "kd": KD, "target_quaternion": [1.0, 0.0, 0.0, 0.0], "sample_interval": h}
    ref = model.simulate(controller=builtin, **scen)
    assert res["t"].shape == ref["t"].shape == (101,)
    for k in ["quaternion", "omega", "control_torque", "hinge_angle:panel_a"]:
        scale = max(1.0, float(np.abs(ref[k]).max()))
        np.testing.assert_allclose(res[k], ref[k], rtol=0, atol=1e-12 * scale, err_msg=k)


def test_read_log_round_trip(two_panels, tmp_path):  # noqa: F811
    _, _, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    log = tmp_path / "run.mcap"
    scen = dict(SCEN, duration=5.0, input=[{"channel": "torque_x", "profile": "pulse", "value": 0.5, "start": 1.0, "duration": 1.0}])
    res = model.simulate(controller=pd, control_interval=0.05, log=log, **scen)
    chans = dasfa.read_log(log)
    # the JSON topics; read_log leaves out the Foxglove scene (/tf, /scene:
    # protobuf, tests/test_foxglove.py) and a Python controller has no /target
    assert set(chans) == {"/attitude", "/rates", "/hinges", "/modes", "/inputs", "/nodes", "/energy", "/status"}
    n = len(res["t"])
    for topic in ["/attitude", "/rates", "/hinges", "/modes", "/inputs", "/energy"]:
        t = chans[topic]["t"]
        assert t.shape == (n,) and np.all(np.diff(t) > 0), topic
        np.testing.assert_array_equal(t, res["t"])
    a = chans["/attitude"]
    assert a["quaternion"].shape == (n, 4) and a["quaternion"].flags.c_contiguous
    np.testing.assert_array_equal(a["quaternion"], res["quaternion"])
    np.testing.assert_array_equal(chans["/rates"]["omega"], res["omega"])
    np.testing.assert_allclose(chans["/rates"]["omega_deg_s"], np.degrees(res["omega"]), rtol=1e-15)
    np.testing.assert_array_equal(chans["/inputs"]["control_torque"], res["control_torque"])
    np.testing.assert_array_equal(chans["/inputs"]["torque_x"], res["input:torque_x"])
    assert res["input:torque_x"].max() == 0.5
    np.testing.assert_allclose(chans["/hinges"]["panel_a.angle_deg"], np.degrees(res["hinge_angle:panel_a"]), rtol=1e-15)
    assert list(chans["/hinges"]["panel_a.kind"][:2]) == ["free", "free"]
    np.testing.assert_array_equal(chans["/modes"]["panel_b.eta"], res["eta:panel_b"])
    np.testing.assert_allclose(chans["/energy"]["total"], res["kinetic"] + res["potential"], rtol=1e-15)
    st = chans["/status"]
    assert list(st["level"]) == ["ok"]
    md = dasfa.read_log_metadata(log)
    assert md["result"]["status"] == "ok" and md["dasfa"]["model"] == "two_panels"
    assert md["dasfa"]["controller"].startswith("python callable pd")


class Boom(RuntimeError):
    pass


def test_controller_exception_propagates_and_the_log_is_closed(two_panels, tmp_path):  # noqa: F811
    _, _, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    log = tmp_path / "fail.mcap"

    def failing_controller(t, y):
        if t > 1.0:
            raise Boom(f"sensor lost at t = {t:.2f}")
        return pd(t, y)

    with pytest.raises(Boom, match="sensor lost at t = 1.05") as info:
        model.simulate(controller=failing_controller, control_interval=0.05, log=log, **dict(SCEN, duration=5.0))
    assert any(e.name == "failing_controller" for e in info.traceback)
    chans = dasfa.read_log(log)
    assert chans["/attitude"]["t"][-1] == pytest.approx(1.0)
    assert list(chans["/status"]["level"]) == ["error"]
    assert "sensor lost" in chans["/status"]["message"][0]
    assert dasfa.read_log_metadata(log)["result"]["status"] == "error"


def test_controller_return_value_is_checked(two_panels):  # noqa: F811
    _, _, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    with pytest.raises(ValueError, match=r"expected shape \(3,\), got \(2,\)"):
        model.simulate(controller=lambda t, y: [0.0, 0.0], duration=1.0)
    with pytest.raises(TypeError, match="callable"):
        model.simulate(controller=3.0, duration=1.0)
    with pytest.raises(ValueError, match="whole multiple"):
        model.simulate(controller=pd, control_interval=0.03, duration=1.0, log_interval=0.1)


def test_simulate_from_a_file_with_overrides(two_panels, tmp_path):  # noqa: F811
    _, _, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    scen = tmp_path / "sim.toml"
    scen.write_text(
        'name = "file"\nduration = 2.0\nlog_interval = 0.5\n[integrator]\nmethod = "rk4"\nstep = 0.001\n'
        '[initial]\nrate_deg_s = [0.0, 0.0, 1.0]\n'
    )
    a = model.simulate(scen)
    assert a["t"].tolist() == [0.0, 0.5, 1.0, 1.5, 2.0]
    b = model.simulate(scen, duration=1.0, step=0.0005)
    assert b["t"].tolist() == [0.0, 0.5, 1.0]
    np.testing.assert_allclose(b["omega"][-1], a["omega"][2], rtol=1e-6, atol=1e-9 * np.abs(a["omega"]).max())
    # angular momentum is conserved without torques
    h = a["angular_momentum_n"]
    np.testing.assert_allclose(h, np.broadcast_to(h[0], h.shape), atol=1e-9 * np.abs(h).max())
    with pytest.raises(dasfa.ModelError, match="duratio"):
        model.simulate(duratio=1.0)
    with pytest.raises(FileNotFoundError):
        model.simulate(tmp_path / "missing.toml")
    with pytest.raises(FileNotFoundError):
        dasfa.read_log(tmp_path / "missing.mcap")


def test_integration_releases_the_gil(two_panels):  # noqa: F811
    """While a simulation integrates in a thread, Python code keeps running."""
    import threading

    _, _, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    done = threading.Event()
    result = {}

    def work():
        result["run"] = model.simulate(**dict(SCEN, duration=20000.0, log_interval=100.0))
        done.set()

    th = threading.Thread(target=work)
    th.start()
    turns = 0
    while not done.is_set():
        turns += 1
    th.join()
    assert result["run"]["t"][-1] == pytest.approx(20000.0)
    assert turns > 1000  # with the GIL held for the whole run: a handful at most


def test_named_sensors_and_a_hinge_rate_command():
    """A callable with named sensors and actuators: it commands the rate of
    the driven array of the DASFA 2.0 example; with no external torque the
    angular momentum in N stays where it was across the rate jumps, the
    hinge rate is the command, and the callable sees the sensors it named."""
    import pathlib

    model = dasfa.Model.from_toml(pathlib.Path(__file__).resolve().parents[3] / "examples" / "dasfa2" / "model.toml")
    seen = []

    def ctl(t, y):
        seen.append(y.copy())
        return [0.0 if t < 0.1 else (0.04 if t < 0.3 else -0.02)]

    run = model.simulate(
        controller=ctl,
        sensors=["hinge_rate:array_py", "omega_z"],
        actuators=["hinge_rate_command:array_py"],
        control_interval=0.05,
        duration=0.5,
        log_interval=0.05,
        integrator={"method": "rk4", "step": 1e-3},
    )
    assert all(len(y) == 2 for y in seen)
    h = run["angular_momentum_n"]
    scale = np.abs(h).max() + 1.0
    assert np.abs(h - h[0]).max() <= 1e-9 * scale
    rate = run["hinge_rate:array_py"]
    np.testing.assert_array_equal(rate[run["t"] < 0.1 - 1e-9], 0.0)
    np.testing.assert_allclose(rate[(run["t"] > 0.1 + 1e-9) & (run["t"] < 0.3 - 1e-9)], 0.04, rtol=0, atol=1e-15)
    # at rest until the array starts at t = 0.1 s; then the body turns the
    # other way (momentum exchange)
    np.testing.assert_array_equal(run["omega"][1], 0.0)
    assert abs(run["omega"][3, 0]) > 1e-7
    with pytest.raises(dasfa.DasfaError, match="not a driven hinge"):
        model.simulate(controller=ctl, actuators=["hinge_rate_command:array_my"], duration=0.1, log_interval=0.05)
    with pytest.raises(ValueError, match="one per actuator"):
        model.simulate(controller=lambda t, y: [1.0, 2.0], actuators=["torque_z"], duration=0.1, log_interval=0.05)
    with pytest.raises(ValueError, match="controller="):
        model.simulate(actuators=["torque_z"], duration=0.1, log_interval=0.05)
