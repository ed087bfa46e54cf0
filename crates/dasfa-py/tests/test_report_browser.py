"""`dasfa report` opened in a real browser (headless Chromium through
chromedriver, selenium) with the network disabled: no console error, every
section present, the system-mode table one row per mode with the
frequencies of model.json, the 3D view drawn and moving, the Bode data
points equal to `dasfa linearize --bode`. Screenshots of each section go to
out/report-browser/ in the repository (not committed) for a person to look at.

Needs the Debian packages `chromium` and `chromium-driver` and the PyPI
package `selenium`; without them the test is skipped, except under CI
(DASFA_REQUIRE_BROWSER=1, set by .ci/run), where it fails.
"""

from __future__ import annotations

import base64
import csv
import json
import os
import pathlib
import shutil
import subprocess
from typing import Any, NoReturn

import pytest

from conftest import REPO, cli_binary

SECTIONS = ["spacecraft", "components", "system-modes", "frequency-response", "campbell", "time-histories"]
# dasfa1 has no rotating appendage (no Campbell diagram) and its report no log
DASFA2_ONLY = ("campbell", "time-histories")


def _missing(why: str) -> NoReturn:
    if os.environ.get("DASFA_REQUIRE_BROWSER"):
        pytest.fail(f"DASFA_REQUIRE_BROWSER is set but {why}")
    pytest.skip(why)


@pytest.fixture(scope="module")
def browser() -> Any:
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        _missing("selenium is not installed (pip install selenium)")
    chrome = shutil.which("chromium") or shutil.which("chromium-browser")
    driver_bin = shutil.which("chromedriver")
    if chrome is None or driver_bin is None:
        _missing("chromium / chromedriver are not installed (apt-get install chromium chromium-driver)")
    opts = webdriver.ChromeOptions()
    opts.binary_location = chrome
    for a in [
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--window-size=1200,900",
        # no network: every host unresolvable, every request to a dead proxy
        "--host-resolver-rules=MAP * ~NOTFOUND",
        "--proxy-server=http://127.0.0.1:9",
        "--allow-file-access-from-files",
    ]:
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(service=Service(driver_bin), options=opts)
    d.execute_cdp_cmd("Network.enable", {})
    d.execute_cdp_cmd(
        "Network.emulateNetworkConditions",
        {"offline": True, "latency": 0, "downloadThroughput": 0, "uploadThroughput": 0},
    )
    yield d
    d.quit()


def run(cli: pathlib.Path, *args: str, cwd: pathlib.Path) -> None:
    r = subprocess.run([str(cli), *args], cwd=cwd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


@pytest.fixture(scope="module")
def reports(tmp_path_factory: pytest.TempPathFactory) -> dict[str, pathlib.Path]:
    """Both examples' reports; dasfa2's with the log of a 12 s slew."""
    cli = cli_binary()
    if cli is None or not cli.exists():
        if os.environ.get("DASFA_REQUIRE_CLI"):
            pytest.fail("DASFA_REQUIRE_CLI is set but the dasfa CLI was not found (set DASFA_CLI)")
        pytest.skip("the dasfa CLI is not built (scripts/test.sh builds it)")
    work = tmp_path_factory.mktemp("report")
    ex = work / "examples"
    shutil.copytree(REPO / "examples", ex)
    slew = (ex / "dasfa2/slew.toml").read_text().replace("duration = 120.0", "duration = 12.0")
    (ex / "dasfa2/slew12.toml").write_text(slew)
    run(cli, "simulate", "examples/dasfa2/model.toml", "--scenario", "examples/dasfa2/slew12.toml",
        "-o", "slew.mcap", cwd=work)
    run(cli, "report", "examples/dasfa2/model.toml", "--log", "slew.mcap", "-o", "dasfa2.html",
        "--figures", "figures", cwd=work)
    run(cli, "report", "examples/dasfa1/model.toml", "-o", "dasfa1.html", cwd=work)
    for m in ["dasfa1", "dasfa2"]:
        run(cli, "build", f"examples/{m}/model.toml", "-o", f"build-{m}", "--quiet", cwd=work)
        run(cli, "linearize", f"examples/{m}/model.toml", "--bode", "torque_z:attitude_z",
            "--bode", "torque_x:rate_x", "-o", f"lin-{m}", "--quiet", cwd=work)
    return {"dasfa1": work / "dasfa1.html", "dasfa2": work / "dasfa2.html", "work": work}


def canvas_png(d: Any) -> bytes:
    url = d.execute_script("return document.getElementById('canvas3d').toDataURL('image/png');")
    return base64.b64decode(url.split(",", 1)[1])


@pytest.mark.parametrize("name", ["dasfa1", "dasfa2"])
def test_report_in_a_browser_offline(browser: Any, reports: dict[str, pathlib.Path], name: str) -> None:
    from selenium.webdriver.common.by import By

    d = browser
    page = reports[name]
    work = reports["work"]
    d.get_log("browser")  # drop what came before
    d.get(page.as_uri())
    # nothing fetched: every script, style and image is inline
    resources = d.execute_script("return performance.getEntriesByType('resource').length;")
    assert resources == 0
    # every section, with its heading; the plots are inline SVG
    want = SECTIONS if name == "dasfa2" else [s for s in SECTIONS if s not in DASFA2_ONLY]
    for s in want:
        el = d.find_element(By.ID, s)
        assert el.find_element(By.TAG_NAME, "h2").text
    for s in want[1:]:
        if s != "system-modes":
            assert d.find_elements(By.CSS_SELECTOR, f"#{s} figure.plot svg"), s
    # the system-mode table: one row per mode, the frequencies of model.json
    mj = json.loads((work / f"build-{name}/model.json").read_text())
    freqs = mj["system_modes"]["frequencies_hz"]
    rows = d.find_elements(By.CSS_SELECTOR, "#mode-table tbody tr")
    assert len(rows) == len(freqs)
    for r, f in zip(rows, freqs):
        got = float(r.get_attribute("data-frequency-hz"))
        assert abs(got - f) <= 1e-12 * max(abs(f), 1.0), (got, f)
        assert r.find_elements(By.TAG_NAME, "td")[1].text.startswith(f"{f:.4f}")
    # the 3D view: drawn (not blank) and moving (two phases of a mode differ)
    n_rigid = mj["system_modes"]["n_rigid"]
    d.execute_script("window.dasfaViewer.animate.checked = false;")
    blank = d.execute_script(
        "var c = document.createElement('canvas'); c.width = 900; c.height = 520;"
        "var x = c.getContext('2d'); x.fillStyle = '#fff'; x.fillRect(0, 0, 900, 520);"
        "return c.toDataURL('image/png');"
    )
    d.execute_script(f"window.dasfaViewer.selectMode({n_rigid}); window.dasfaViewer.drawAt(Math.PI / 2);")
    a = canvas_png(d)
    assert a != base64.b64decode(blank.split(",", 1)[1])
    d.execute_script("window.dasfaViewer.drawAt(3 * Math.PI / 2);")
    b = canvas_png(d)
    assert a != b
    # the Bode data points: those of `dasfa linearize --bode` (bode.csv's precision)
    data = d.execute_script("return JSON.parse(document.getElementById('dasfa-data').textContent);")
    with open(work / f"lin-{name}/bode.csv") as fh:
        table = list(csv.reader(fh))
    head, body = table[0], table[1:]
    for pair in ["torque_z->attitude_z", "torque_x->rate_x"]:
        i, o = pair.split("->")
        entry = next(e for e in data["bode"] if e["input"] == i and e["output"] == o)
        cm, cp = head.index(f"{pair} magnitude_db"), head.index(f"{pair} phase_deg")
        assert len(entry["frequencies_hz"]) == len(body)
        for k, row in enumerate(body):
            assert abs(entry["frequencies_hz"][k] - float(row[0])) <= 1e-6 * float(row[0])
            assert abs(entry["magnitude_db"][k] - float(row[cm])) <= 1e-6 + 1e-9 * abs(float(row[cm]))
            assert abs(entry["phase_deg"][k] - float(row[cp])) <= 1e-4
    # no console error (nor warning from the page's script)
    logs = [e for e in d.get_log("browser") if e["level"] in ("SEVERE", "WARNING")]
    assert logs == [], logs
    # screenshots for a person: out/report-browser/NAME-SECTION.png
    shots = REPO / "out/report-browser"
    shots.mkdir(parents=True, exist_ok=True)
    for s in want:
        d.find_element(By.ID, s).screenshot(str(shots / f"{name}-{s}.png"))
    if name == "dasfa2":
        # the attitude with the PD controller's target (/target), dashed, in the legend
        att = d.find_element(By.CSS_SELECTOR, '#time-histories figure[data-figure="log-attitude"] svg')
        svg = att.get_attribute("outerHTML")
        for legend in ["phi_x", "phi_z", "target phi_x", "target phi_z", "angle [deg]", "time [s]"]:
            assert legend in svg, legend
        assert d.find_elements(By.CSS_SELECTOR, '#time-histories figure[data-figure="log-attitude-error"] svg')
        figs = sorted(p.name for p in (work / "figures").iterdir())
        assert "reduction-values.svg" in figs and "log-attitude.svg" in figs
        assert "campbell-array_py.svg" in figs
        assert page.stat().st_size < 5_000_000


def test_model_report_and_mode_shape(tmp_path: pathlib.Path) -> None:
    """Python's `Model.report` writes the same report; `mode_shape(i)` gives
    node displacements in B: a rigid-body mode moves every node of every
    component as one rigid body (d = a + w x p, fitted over all nodes)."""
    import numpy as np

    import dasfa

    m = dasfa.build(str(REPO / "examples/dasfa2/model.toml"))
    out = tmp_path / "r.html"
    m.report(out)
    text = out.read_text()
    for s in SECTIONS[:-1]:
        assert f'id="{s}"' in text
    names = {"truss_module", "array_py", "array_my", "antenna"}
    n_rigid = m.system_modes().n_rigid
    for k in range(n_rigid):
        shape = m.mode_shape(k)
        assert set(shape) == names
        p = np.vstack([shape[c]["positions"] for c in sorted(names)])
        d = np.vstack([shape[c]["displacements"] for c in sorted(names)])
        for c in names:
            assert shape[c]["positions"].shape == shape[c]["displacements"].shape
            assert shape[c]["positions"].dtype == np.float64
            assert len(shape[c]["node_ids"]) == len(shape[c]["positions"])
        # d_j = a + w x p_j  <=>  d_j = [I, -skew(p_j)] [a; w]
        rows = []
        for pj in p:
            sk = np.array([[0, -pj[2], pj[1]], [pj[2], 0, -pj[0]], [-pj[1], pj[0], 0]])
            rows.append(np.hstack([np.eye(3), -sk]))
        A = np.vstack(rows)
        x, *_ = np.linalg.lstsq(A, d.ravel(), rcond=None)
        assert np.abs(A @ x - d.ravel()).max() <= 1e-9 * np.abs(d).max()
    # an elastic mode bends the structure: not rigid
    shape = m.mode_shape(n_rigid)
    assert max(np.abs(v["displacements"]).max() for v in shape.values()) > 0
    with pytest.raises(IndexError, match="out of range"):
        m.mode_shape(10_000)
