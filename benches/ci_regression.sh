#!/usr/bin/env bash
# CI regression bench: instruction counts (callgrind, through gungraun) of the
# fixed, seeded, single-threaded cases in benches/benches/ci_regression.rs,
# compared with the committed baseline benches/baseline/ci_regression.json.
#
#   benches/ci_regression.sh            run and compare; exit 1 on a rise of
#                                       more than the baseline's tolerance (5 %)
#   benches/ci_regression.sh --update   run and write the baseline (commit it)
#
# Needs valgrind and gungraun-runner of the same version as the gungraun
# dev-dependency (.ci/run installs both).
set -euo pipefail
cd "$(dirname "$0")/.."
mode="${1:-check}"
baseline=benches/baseline/ci_regression.json
target="${CARGO_TARGET_DIR:-$PWD/target}"

want=$(grep -A1 '^name = "gungraun"$' Cargo.lock | sed -n 's/^version = "\(.*\)"$/\1/p')
have=$(gungraun-runner --version 2>/dev/null | awk '{print $2}' || true)
if [ "$want" != "$have" ]; then
    echo "ci_regression: gungraun-runner $want needed, found '${have:-none}':" >&2
    echo "  cargo install gungraun-runner --version $want --locked" >&2
    exit 2
fi

# The benches run the simulation kernel's scalar path (DASFA_SIMD=scalar, set
# in benches/benches/ci_regression.rs): valgrind 3.19 stops with SIGILL on an
# AVX encoding (a register-to-register VMOVQ) that the compiler may or may not
# emit in the SIMD kernel, depending on the code layout of the build.
out="$target/gungraun/dasfa-benches/ci_regression"
rm -rf "$out"
cargo bench -p dasfa-benches --bench ci_regression -- --save-summary=json

python3 - "$mode" "$baseline" "$out" <<'EOF'
import json, pathlib, platform, subprocess, sys

mode, baseline_path, out = sys.argv[1], pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3])
counts = {}
for f in sorted(out.rglob("summary.json")):
    d = json.loads(f.read_text())
    name = f"{d['module_path']}.{d['id']}"
    cg = [p for p in d["profiles"] if p["tool"] == "Callgrind"]
    counts[name] = int(cg[0]["data"]["total"]["metrics"]["Ir"]["values"]["new"])
if not counts:
    sys.exit(f"ci_regression: no summary.json under {out}")

def version(cmd):
    try:
        return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"

env = {"rustc": version(["rustc", "--version"]), "valgrind": version(["valgrind", "--version"]),
       "machine": platform.machine()}
if mode == "--update":
    tol = 3.0
    if baseline_path.exists():
        tol = json.loads(baseline_path.read_text()).get("tolerance_percent", tol)
    doc = {"comment": "Callgrind instruction counts (Ir) of benches/benches/ci_regression.rs; "
                      "refresh with benches/ci_regression.sh --update",
           "tolerance_percent": tol, "recorded_with": env,
           "instructions": counts}
    baseline_path.parent.mkdir(parents=True, exist_ok=True)
    baseline_path.write_text(json.dumps(doc, indent=2) + "\n")
    for k, v in counts.items():
        print(f"baseline {k}: {v} instructions")
    print(f"wrote {baseline_path}")
    sys.exit(0)

base = json.loads(baseline_path.read_text())
tol = float(base["tolerance_percent"])
if base.get("recorded_with", {}).get("rustc") != env["rustc"]:
    print(f"note: baseline recorded with {base.get('recorded_with', {}).get('rustc')}, "
          f"running {env['rustc']}: counts may shift with the compiler")
failed = passed = 0
for name in sorted(set(base["instructions"]) | set(counts)):
    old, new = base["instructions"].get(name), counts.get(name)
    if old is None or new is None:
        print(f"FAIL {name}: {'not in the baseline' if old is None else 'not run'} "
              f"(refresh: benches/ci_regression.sh --update)")
        failed += 1
        continue
    change = 100.0 * (new - old) / old
    verdict = "FAIL" if change > tol else "ok"
    hint = ""
    if change < -tol:
        hint = "  (faster than the baseline: refresh it with benches/ci_regression.sh --update)"
    print(f"{verdict:4} {name}: {new} instructions, baseline {old} ({change:+.3f} %, limit +{tol:g} %){hint}")
    failed += verdict == "FAIL"
    passed += verdict == "ok"
if failed:
    print(f"ci_regression: FAILED, {failed} of {failed + passed} benchmarks over +{tol:g} % of the baseline or missing")
    sys.exit(1)
print(f"ci_regression: OK, all {passed} benchmarks within +{tol:g} % of the baseline")
EOF
