"""The FMU of `dasfa fmu` checked with a client we did not write (FMPy):
its modelDescription.xml validates, FMPy's co-simulation with piecewise-
constant inputs reproduces dasfa's own run of the same zero-order-hold
inputs (the core's sampled loop, as `dasfa simulate` runs it) to 1e-9, two
instances do not interfere, instantiate/reset/free does not leak, and bad
calls return an error status with a logged message (docs/fmu.md)."""

from __future__ import annotations

import ctypes
import os
import pathlib
import shutil
import subprocess
import zipfile

import numpy as np
import pytest

import dasfa

REPO = pathlib.Path(__file__).resolve().parents[3]
EXAMPLES = REPO / "examples"

try:
    import fmpy  # type: ignore[import-untyped]
    import fmpy.fmi1  # type: ignore[import-untyped]
    import fmpy.fmi2  # type: ignore[import-untyped]
    from fmpy.validation import validate_fmu  # type: ignore[import-untyped]
except ImportError:  # pragma: no cover - CI installs fmpy
    if os.environ.get("DASFA_REQUIRE_PY"):
        raise
    pytest.skip("fmpy is not installed (pip install fmpy)", allow_module_level=True)

OUTPUTS = ["q_w", "q_x", "q_y", "q_z", "omega_x", "omega_y", "omega_z"]
INPUTS = ["torque_x", "torque_y", "torque_z"]
LEVELS = np.array([[0.3, -0.2, 0.5], [-0.4, 0.1, 0.0], [0.0, 0.6, -0.3], [0.2, 0.0, 0.4]])


def export(cli: pathlib.Path, model: str, out: pathlib.Path, outputs: list[str]) -> pathlib.Path:
    subprocess.run(
        [str(cli), "fmu", str(EXAMPLES / model / "model.toml"), "-o", str(out), "--output", ",".join(outputs), "--quiet"],
        check=True,
    )
    return out


@pytest.fixture(scope="module")
def fmu2(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    from conftest import cli_binary

    cli = cli_binary()
    if cli is None or not cli.exists():
        pytest.fail("the dasfa CLI is not built (scripts/test.sh builds it; set DASFA_CLI)")
    out = tmp_path_factory.mktemp("fmu") / "dasfa2.fmu"
    return export(cli, "dasfa2", out, OUTPUTS + ["hinge_angle:array_py", "hinge_rate:array_py"])


def test_model_description_validates_and_lists_the_variables(fmu2: pathlib.Path) -> None:
    assert validate_fmu(str(fmu2)) == []
    md = fmpy.read_model_description(str(fmu2), validate=True)
    assert md.fmiVersion == "2.0" and md.coSimulation is not None
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    v = {x.name: x for x in md.modelVariables}
    assert (v["torque_z"].causality, v["torque_z"].variability, v["torque_z"].unit) == ("input", "continuous", "N.m")
    assert (v["omega_x"].causality, v["omega_x"].unit) == ("output", "rad/s")
    assert v["hinge_angle:array_py"].unit == "rad" and v["q_w"].unit == "1"
    p = v["integrator.method"]
    assert (p.causality, p.variability, p.type) == ("parameter", "fixed", "Integer")
    assert float(v["initial.hinge_angle:array_py"].start) == pytest.approx(np.radians(30.0))
    assert {u.name for u in md.unitDefinitions} >= {"N.m", "rad", "rad/s", "1"}
    names = zipfile.ZipFile(fmu2).namelist()
    assert "binaries/linux64/dasfa2_example.so" in names and "resources/model.toml" in names


def input_table(duration: float, hold: float) -> np.ndarray:
    """Piecewise-constant torques, a new level every `hold` s (repeated
    times: FMPy applies the value after each jump from its time on)."""
    n = int(round(duration / hold))
    rows = []
    for k in range(n):
        lv = LEVELS[k % len(LEVELS)]
        rows.append((k * hold, *lv))
        rows.append(((k + 1) * hold, *lv))
    return np.array(rows, dtype=[("time", np.float64)] + [(c, np.float64) for c in INPUTS])


def level_at(t: float, hold: float) -> np.ndarray:
    return LEVELS[int(np.floor(t / hold + 1e-9)) % len(LEVELS)]


RK4 = {"integrator.method": 1, "integrator.step": 1e-3}
INITIAL_RATE = [0.001, -0.002, 0.003]


@pytest.mark.parametrize("comm", [0.001, 0.01, 0.1])
def test_fmpy_reproduces_the_dasfa_run_with_the_same_inputs(fmu2: pathlib.Path, comm: float) -> None:
    """array_py is a driven hinge (turning at its model rate) and the
    others are fixed: both kinds are in the run."""
    duration = 0.4 if comm < 0.01 else 1.0
    hold = max(comm, 0.05)
    start = dict(RK4, **{f"initial.rate_{a}": w for a, w in zip("xyz", INITIAL_RATE)})
    res = fmpy.simulate_fmu(
        str(fmu2),
        stop_time=duration,
        output_interval=comm,
        input=input_table(duration, hold),
        start_values=start,
    )
    model = dasfa.Model.from_toml(EXAMPLES / "dasfa2" / "model.toml")
    ref = model.simulate(
        controller=lambda t, y: level_at(t, hold),
        control_interval=comm,
        duration=duration,
        log_interval=comm,
        integrator={"method": "rk4", "step": 1e-3},
        initial={"rate_deg_s": list(np.degrees(INITIAL_RATE))},
    )
    assert len(res) == len(ref["t"])
    np.testing.assert_allclose(res["time"], ref["t"], rtol=0, atol=1e-12)
    got_q = np.column_stack([res[c] for c in OUTPUTS[:4]])
    got_w = np.column_stack([res[c] for c in OUTPUTS[4:]])
    np.testing.assert_allclose(got_q, ref["quaternion"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(got_w, ref["omega"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res["hinge_angle:array_py"], ref["hinge_angle:array_py"], rtol=0, atol=1e-9)
    # the inputs did something
    assert np.abs(got_w[-1] - np.array(INITIAL_RATE)).max() > 1e-6


RATE_INPUTS = ["torque_z", "hinge_rate_command:array_py"]
RATE_LEVELS = np.array([[0.3, 0.02], [-0.2, -0.03], [0.0, 0.0], [0.4, 0.05]])


@pytest.fixture(scope="module")
def fmu_rate(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    from conftest import cli_binary

    cli = cli_binary()
    assert cli is not None and cli.exists()
    out = tmp_path_factory.mktemp("fmu_rate") / "dasfa2_rate.fmu"
    subprocess.run(
        [str(cli), "fmu", str(EXAMPLES / "dasfa2" / "model.toml"), "-o", str(out), "--input", ",".join(RATE_INPUTS),
         "--output", ",".join(OUTPUTS + ["hinge_angle:array_py", "hinge_rate:array_py"]), "--quiet"],
        check=True,
    )
    return out


@pytest.mark.parametrize("comm", [0.001, 0.01, 0.1])
def test_fmpy_reproduces_dasfa_with_a_driven_hinge_rate_command(fmu_rate: pathlib.Path, comm: float) -> None:
    """array_py driven by a piecewise-constant rate command (an FMU input):
    FMPy and dasfa's own sampled run of the same commands agree to 1e-9 (at
    the instants of a rate change, see below); the hinge angle is the
    integral of the commanded rates."""
    md = fmpy.read_model_description(str(fmu_rate))
    v = {x.name: x for x in md.modelVariables}
    r = v["hinge_rate_command:array_py"]
    assert (r.causality, r.unit) == ("input", "rad/s")
    assert float(r.start) == pytest.approx(np.radians(0.06))  # the model's drive rate
    duration = 0.4 if comm < 0.01 else 1.0
    hold = max(comm, 0.05)
    n = int(round(duration / hold))
    rows = []
    for k in range(n):
        lv = RATE_LEVELS[k % len(RATE_LEVELS)]
        rows += [(k * hold, *lv), ((k + 1) * hold, *lv)]
    table = np.array(rows, dtype=[("time", np.float64)] + [(c, np.float64) for c in RATE_INPUTS])
    start = dict(RK4, **{f"initial.rate_{a}": w for a, w in zip("xyz", INITIAL_RATE)})
    res = fmpy.simulate_fmu(str(fmu_rate), stop_time=duration, output_interval=comm, input=table, start_values=start)
    model = dasfa.Model.from_toml(EXAMPLES / "dasfa2" / "model.toml")
    ref = model.simulate(
        controller=lambda t, y: RATE_LEVELS[int(np.floor(t / hold + 1e-9)) % len(RATE_LEVELS)],
        actuators=RATE_INPUTS,
        sensors=[],
        control_interval=comm,
        duration=duration,
        log_interval=comm,
        integrator={"method": "rk4", "step": 1e-3},
        initial={"rate_deg_s": list(np.degrees(INITIAL_RATE))},
    )
    assert len(res) == len(ref["t"])
    t = ref["t"]
    level = np.array([int(np.floor(x / hold + 1e-9)) % len(RATE_LEVELS) for x in t])
    # At the instant of a rate change the body rate jumps (momentum
    # exchange): FMPy records the outputs at t before it sets the input of
    # the next step (the left limit), dasfa's log after its controller acted
    # (the right limit). Everywhere else the two agree; there FMPy shows the
    # old rate and dasfa the new one.
    jump = np.concatenate([[False], level[1:] != level[:-1]])
    assert jump.sum() >= 3
    keep = ~jump
    for names, want in [(OUTPUTS[:4], ref["quaternion"]), (OUTPUTS[4:], ref["omega"])]:
        got = np.column_stack([res[x] for x in names])
        np.testing.assert_allclose(got[keep], want[keep], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res["hinge_angle:array_py"], ref["hinge_angle:array_py"], rtol=0, atol=1e-9)
    rate = res["hinge_rate:array_py"]
    np.testing.assert_allclose(rate[keep], ref["hinge_rate:array_py"][keep], rtol=0, atol=1e-12)
    np.testing.assert_allclose(rate[jump], RATE_LEVELS[(level[jump] - 1) % len(RATE_LEVELS), 1], rtol=0, atol=1e-12)
    # the angle integrates the held rates: theta(t_k) = theta0 + sum of rate * step
    held = RATE_LEVELS[level[:-1], 1]
    angle = np.radians(30.0) + np.concatenate([[0.0], np.cumsum(held * np.diff(t))])
    np.testing.assert_allclose(res["hinge_angle:array_py"], angle, rtol=0, atol=1e-12)


def test_fmpy_reproduces_dasfa_simulate_on_a_fixed_hinge_model(tmp_path: pathlib.Path) -> None:
    """dasfa1 (all hinges fixed) with a constant torque: the CLI's MCAP log
    and FMPy agree to 1e-9 at every communication point."""
    from conftest import cli_binary

    cli = cli_binary()
    assert cli is not None and cli.exists()
    fmu = export(cli, "dasfa1", tmp_path / "dasfa1.fmu", OUTPUTS)
    step, comm, duration = 1e-4, 0.01, 0.3
    scen = tmp_path / "s.toml"
    scen.write_text(
        f"duration = {duration}\nlog_interval = {comm}\n[integrator]\nmethod = \"rk4\"\nstep = {step}\n"
        "[[input]]\nchannel = \"torque_y\"\nprofile = \"constant\"\nvalue = 0.7\n"
    )
    log = tmp_path / "run.mcap"
    subprocess.run([str(cli), "simulate", str(EXAMPLES / "dasfa1" / "model.toml"), "--scenario", str(scen), "-o", str(log), "--quiet"], check=True)
    ch = dasfa.read_log(log)
    table = np.array([(0.0, 0.0, 0.7, 0.0)], dtype=[("time", np.float64)] + [(c, np.float64) for c in INPUTS])
    res = fmpy.simulate_fmu(
        str(fmu), stop_time=duration, output_interval=comm, input=table,
        start_values={"integrator.method": 1, "integrator.step": step},
    )
    np.testing.assert_allclose(res["time"], ch["/attitude"]["t"], atol=1e-12)
    got = np.column_stack([res[c] for c in OUTPUTS[:4]])
    np.testing.assert_allclose(got, ch["/attitude"]["quaternion"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.column_stack([res[c] for c in OUTPUTS[4:]]), ch["/rates"]["omega"], rtol=0, atol=1e-9)
    assert abs(res["omega_y"][-1]) > 1e-5


class Slave:
    """A low-level FMPy instance with a logger that keeps the messages."""

    def __init__(self, unzipped: str, name: str = "s") -> None:
        self.md = fmpy.read_model_description(unzipped)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []

        def logger(env, inst, status, cat, msg):  # type: ignore[no-untyped-def]
            self.messages.append((status, msg.decode()))

        self.cb = fmpy.fmi2.fmi2CallbackFunctions()
        self.cb.logger = fmpy.fmi2.fmi2CallbackLoggerTYPE(logger)
        self.cb.allocateMemory = fmpy.fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        self.cb.freeMemory = fmpy.fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.free)
        self.fmu = fmpy.fmi2.FMU2Slave(
            guid=self.md.guid, unzipDirectory=unzipped, modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name
        )
        self.fmu.instantiate(callbacks=self.cb)

    def start(self, **reals: float) -> None:
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.setInteger([self.vr["integrator.method"]], [1])
        self.fmu.setReal([self.vr["integrator.step"]], [1e-3])
        for k, x in reals.items():
            self.fmu.setReal([self.vr[k]], [x])
        self.fmu.exitInitializationMode()

    def get(self, names: list[str]) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))


@pytest.fixture(scope="module")
def unzipped(fmu2: pathlib.Path, tmp_path_factory: pytest.TempPathFactory) -> str:
    d = tmp_path_factory.mktemp("unzipped")
    zipfile.ZipFile(fmu2).extractall(d)
    return str(d)


def run_alone(unzipped: str, rate_z: float, n: int) -> np.ndarray:
    s = Slave(unzipped)
    s.start(**{"initial.rate_z": rate_z})
    out = []
    for k in range(n):
        s.fmu.setReal([s.vr["torque_x"]], [0.1 * k])
        s.fmu.doStep(k * 0.01, 0.01)
        out.append(s.get(OUTPUTS))
    s.fmu.terminate()
    s.fmu.freeInstance()
    return np.array(out)


def test_two_instances_give_what_each_gives_alone(unzipped: str) -> None:
    n = 20
    alone_a, alone_b = run_alone(unzipped, 0.01, n), run_alone(unzipped, -0.02, n)
    a, b = Slave(unzipped, "a"), Slave(unzipped, "b")
    a.start(**{"initial.rate_z": 0.01})
    b.start(**{"initial.rate_z": -0.02})
    got_a: list[np.ndarray] = []
    got_b: list[np.ndarray] = []
    for k in range(n):
        for s, got in ((a, got_a), (b, got_b)):
            s.fmu.setReal([s.vr["torque_x"]], [0.1 * k])
            s.fmu.doStep(k * 0.01, 0.01)
            got.append(s.get(OUTPUTS))
    np.testing.assert_array_equal(np.array(got_a), alone_a)
    np.testing.assert_array_equal(np.array(got_b), alone_b)
    assert not np.allclose(alone_a, alone_b)
    for s in (a, b):
        s.fmu.terminate()
        s.fmu.freeInstance()


def rss_kb() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise AssertionError("no VmRSS")


def test_instantiate_reset_free_a_thousand_times_leaks_nothing(unzipped: str) -> None:
    def cycle(n: int) -> None:
        for _ in range(n):
            s = Slave(unzipped)
            s.start()
            s.fmu.doStep(0.0, 0.01)
            s.fmu.reset()
            s.start()
            s.fmu.freeInstance()

    cycle(100)  # warm-up: the model cache, FMPy's own allocations
    before = rss_kb()
    cycle(1000)
    grown = rss_kb() - before
    assert grown < 8_000, f"RSS grew by {grown} kB over 1000 cycles"


def test_bad_calls_return_an_error_and_log_what_was_wrong(unzipped: str) -> None:
    s = Slave(unzipped)
    err = fmpy.fmi1.FMICallException

    def fails(f, *args, want: str) -> None:  # type: ignore[no-untyped-def]
        s.messages.clear()
        with pytest.raises(err) as e:
            f(*args)
        assert e.value.status == fmpy.fmi2.fmi2Error
        assert any(status == fmpy.fmi2.fmi2Error and want in m for status, m in s.messages), s.messages

    fails(s.fmu.doStep, 0.0, 0.01, want="fmi2ExitInitializationMode")
    fails(lambda: s.fmu.setupExperiment(tolerance=-1e-6, startTime=0.0), want="tolerance")
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    # a negative parameter is checked with the others when the plant is built
    s.fmu.setReal([s.vr["integrator.rtol"]], [-1.0])
    s.fmu.setInteger([s.vr["integrator.method"]], [2])
    fails(s.fmu.exitInitializationMode, want="integrator.rtol")
    s.fmu.setReal([s.vr["integrator.rtol"]], [1e-8])
    s.fmu.exitInitializationMode()
    fails(s.fmu.setReal, [s.vr["torque_z"]], [float("nan")], want="torque_z")
    fails(s.fmu.getReal, [9999], want="unknown value reference 9999")
    fails(s.fmu.doStep, 0.0, -0.01, want="communication step")
    fails(s.fmu.setReal, [s.vr["initial.rate_x"]], [0.1], want="fixed parameter")
    # the instance still works
    s.fmu.doStep(0.0, 0.01)
    assert np.isfinite(s.get(OUTPUTS)).all()
    s.fmu.terminate()
    s.fmu.freeInstance()


def test_a_missing_library_is_a_clear_error(tmp_path: pathlib.Path) -> None:
    from conftest import cli_binary

    cli = cli_binary()
    assert cli is not None
    lonely = tmp_path / "bin"
    lonely.mkdir()
    shutil.copy(cli, lonely / "dasfa")
    r = subprocess.run(
        [str(lonely / "dasfa"), "fmu", str(EXAMPLES / "dasfa1" / "model.toml"), "-o", str(tmp_path / "x.fmu")],
        capture_output=True,
        text=True,
        env={k: v for k, v in os.environ.items() if k != "DASFA_FMU_LIBRARY"},
    )
    assert r.returncode == 1 and "libdasfa_fmu.so not found" in r.stderr, r.stderr
    assert not (tmp_path / "x.fmu").exists()


def test_ctypes_sees_every_fmi2_function(unzipped: str) -> None:
    lib = ctypes.CDLL(str(pathlib.Path(unzipped) / "binaries" / "linux64" / "dasfa2_example.so"))
    lib.fmi2GetVersion.restype = ctypes.c_char_p
    lib.fmi2GetTypesPlatform.restype = ctypes.c_char_p
    assert lib.fmi2GetVersion() == b"2.0" and lib.fmi2GetTypesPlatform() == b"default"
    for f in ["fmi2DoStep", "fmi2GetFMUstate", "fmi2GetDirectionalDerivative", "fmi2CancelStep", "fmi2GetStringStatus"]:
        assert hasattr(lib, f)


def test_model_export_fmu_from_python(tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Model.export_fmu writes the FMU `dasfa fmu` writes: the same variables,
    and FMPy runs it; the hinge angle of at_angles is the parameter's start."""
    from conftest import cli_binary

    cli = cli_binary()
    assert cli is not None
    monkeypatch.setenv("DASFA_FMU_LIBRARY", str(cli.parent / "libdasfa_fmu.so"))
    model = dasfa.Model.from_toml(EXAMPLES / "dasfa2" / "model.toml").at_angles({"array_py": 40.0}, degrees=True)
    out = tmp_path / "py.fmu"
    model.export_fmu(out, inputs=["torque_z"], outputs=["omega_z", "hinge_angle:array_py"], integrator={"method": "rk4", "step": 1e-3})
    assert validate_fmu(str(out)) == []
    md = fmpy.read_model_description(str(out))
    v = {x.name: x for x in md.modelVariables}
    assert [x.name for x in md.modelVariables if x.causality in ("input", "output")] == ["torque_z", "omega_z", "hinge_angle:array_py"]
    assert float(v["initial.hinge_angle:array_py"].start) == pytest.approx(np.radians(40.0))
    assert int(v["integrator.method"].start) == 1
    table = np.array([(0.0, 1.0)], dtype=[("time", np.float64), ("torque_z", np.float64)])
    res = fmpy.simulate_fmu(str(out), stop_time=0.1, output_interval=0.01, input=table)
    assert res["omega_z"][-1] > 0 and res["hinge_angle:array_py"][0] == pytest.approx(np.radians(40.0))
    with pytest.raises(dasfa.DasfaError, match="torque_q"):
        model.export_fmu(tmp_path / "bad.fmu", inputs=["torque_q"])
    assert not (tmp_path / "bad.fmu").exists()


def test_valgrind_memcheck_finds_no_error_and_no_leak(unzipped: str, tmp_path: pathlib.Path) -> None:
    """A C host (tests/data/fmu_host.c, dlopen) drives two instances through
    init, steps, bad calls, reset, terminate and free under valgrind
    memcheck: no invalid access, no definitely or indirectly lost block."""
    valgrind, gcc = shutil.which("valgrind"), shutil.which("gcc")
    if valgrind is None or gcc is None:
        if os.environ.get("DASFA_REQUIRE_PY"):
            pytest.fail("valgrind and gcc are needed (.ci/run installs valgrind)")
        pytest.skip("valgrind or gcc is not installed")
    host = tmp_path / "fmu_host"
    src = pathlib.Path(__file__).parent / "data" / "fmu_host.c"
    subprocess.run([gcc, "-O1", "-g", "-Wall", "-Werror", "-o", str(host), str(src), "-ldl", "-lm"], check=True)
    md = fmpy.read_model_description(unzipped)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    lib = pathlib.Path(unzipped) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    resources = pathlib.Path(unzipped, "resources").as_uri()
    args = [str(lib), md.guid, resources, str(vr["torque_x"]), str(vr["omega_x"]), "10"]
    # without valgrind first: the host's own checks
    subprocess.run([str(host), *args], check=True, timeout=120)
    run = subprocess.run(
        [
            valgrind,
            "--tool=memcheck",
            "--leak-check=full",
            "--errors-for-leak-kinds=definite,indirect",
            "--show-leak-kinds=definite,indirect",
            "--error-exitcode=99",
            str(host),
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert run.returncode == 0, f"valgrind exit {run.returncode}:\n{run.stderr[-6000:]}"
    assert "ERROR SUMMARY: 0 errors" in run.stderr, run.stderr[-3000:]
