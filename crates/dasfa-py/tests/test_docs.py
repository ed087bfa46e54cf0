"""The documentation runs as written (issue 10), Python side: every ```python
block of README.md and docs/*.md, and every `python` command in their shell
blocks and in the `dasfa --help` texts, runs against the installed module.

Each document runs in a fresh temporary directory holding a copy of the
repository's `examples/`, its Python blocks in order in one namespace (a block
may continue an earlier one) and its shell commands in order between them, so
a snippet can read what a documented `dasfa` command wrote. The `dasfa`
commands themselves are checked by the CLI's test
(crates/dasfa-cli/tests/cli/docs.rs); here they run only in documents that hold
Python, with the CLI of DASFA_CLI first on PATH.
"""

from __future__ import annotations

import os
import pathlib
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass

import pytest

from conftest import REPO, cli_binary

# Commands and blocks that are not run: (document, text it contains) -> why.
# Every entry must match something, so a stale entry fails too.
SKIPS: dict[tuple[str, str], str] = {
    ("README.md", "benches/"): "a benchmark against peers (release builds, pyNastran, slycot): "
    "run by hand as benches/README.md says",
}

SHELLS = {"", "sh", "bash", "shell", "console", "zsh", "text"}


@dataclass
class Step:
    """One thing a document asks to run."""

    doc: str
    line: int
    kind: str  # "python" (a block), "sh" (a command line)
    text: str

    @property
    def where(self) -> str:
        return f"{self.doc}:{self.line}"


def _is_command(line: str) -> bool:
    return bool(re.match(r"(dasfa|python3?)(\s|$)", line)) or (
        line.startswith("cargo run") and " -- " in line and "dasfa-cli" in line
    )


def _shell_lines(doc: str, start: int, lines: list[str]) -> list[Step]:
    """The `dasfa` / `cargo run -p dasfa-cli` / `python` lines of a shell block."""
    joined: list[tuple[int, str]] = []
    cont = False
    for k, raw in enumerate(lines):
        text = raw.rstrip()
        more = text.endswith("\\")
        text = text[:-1] if more else text
        if cont:
            joined[-1] = (joined[-1][0], joined[-1][1] + " " + text.strip())
        else:
            joined.append((start + k, text))
        cont = more
    prompted = any(t.lstrip().startswith("$ ") for _, t in joined)
    out = []
    for n, t in joined:
        t = t.strip()
        if prompted:
            if not t.startswith("$ "):
                continue
            t = t[2:]
        if t.startswith("#") or not _is_command(t):
            continue
        if t.startswith("cargo run"):
            t = "dasfa " + t.split(" -- ", 1)[1]
        out.append(Step(doc, n, "sh", t))
    return out


def steps_of_markdown(doc: str, text: str) -> list[Step]:
    """Python blocks and shell command lines of a Markdown document, in order."""
    lines = text.splitlines()
    steps: list[Step] = []
    i, prev_blank = 0, True
    while i < len(lines):
        t = lines[i].lstrip()
        fence = next((f for f in ("```", "~~~") if t.startswith(f)), None)
        if fence:
            info = t[len(fence) :].strip()
            lang = re.split(r"[,\s{]", info, maxsplit=1)[0] if info else ""
            start = i + 1
            i += 1
            while i < len(lines) and not lines[i].lstrip().startswith(fence):
                i += 1
            body = lines[start:i]
            if lang in ("python", "py"):
                steps.append(Step(doc, start + 1, "python", "\n".join(body)))
            elif lang in SHELLS:
                steps.extend(_shell_lines(doc, start + 1, body))
            i += 1
            prev_blank = False
            continue
        if prev_blank and lines[i].startswith("    ") and not t.startswith(("-", "*", "|")):
            start = i
            while i < len(lines) and (lines[i].startswith("    ") or not lines[i].strip()):
                i += 1
            steps.extend(_shell_lines(doc, start + 1, [line[4:] for line in lines[start:i]]))
            prev_blank = True
            continue
        prev_blank = not t
        i += 1
    return steps


def steps_of_help(name: str, text: str) -> list[Step]:
    """The command lines of a help text's `Example:` sections (the prose
    around them may start with the word "dasfa" too)."""
    lines, inside = [], False
    for line in text.splitlines():
        t = line.strip()
        if t in ("Example:", "Examples:"):
            inside = True
        elif not t:
            inside = False
        elif inside:
            lines.append(line)
    return [Step(name, s.line, "sh", s.text) for s in _shell_lines(name, 1, lines)]


def documents() -> list[str]:
    return ["README.md"] + sorted(f"docs/{p.name}" for p in (REPO / "docs").glob("*.md"))


def _skip_reason(step: Step) -> str | None:
    for (doc, text), why in SKIPS.items():
        if step.doc == doc and text in step.text:
            return why
    return None


def _all_steps() -> list[Step]:
    return [s for d in documents() for s in steps_of_markdown(d, (REPO / d).read_text())]


def run_steps(steps: list[Step], workdir: pathlib.Path, cli: pathlib.Path | None) -> None:
    """Runs the steps in order in `workdir` (a copy of examples/ in it)."""
    shutil.copytree(REPO / "examples", workdir / "examples")
    if any("tests/data/" in s.text for s in steps):
        # commands on the real NASTRAN files the tests read (tests/data/nastran)
        shutil.copytree(REPO / "tests" / "data", workdir / "tests" / "data")
    env = dict(os.environ)
    if cli is not None:
        env["PATH"] = f"{cli.parent}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    namespace: dict[str, object] = {"__name__": "__doc_snippet__"}
    old = os.getcwd()
    os.chdir(workdir)
    try:
        for s in steps:
            if _skip_reason(s):
                continue
            if s.kind == "python":
                code = compile(s.text, s.where, "exec")
                try:
                    exec(code, namespace)
                except Exception as e:  # noqa: BLE001 -- report where the doc fails
                    raise AssertionError(f"{s.where}: the Python block fails: {e!r}") from e
                continue
            cmd = re.sub(r"^python3?(?=\s|$)", lambda _: sys.executable, s.text)
            if cmd.startswith("dasfa") and cli is None:
                pytest.fail(f"{s.where}: `{s.text}` needs the dasfa CLI (set DASFA_CLI)")
            r = subprocess.run(
                ["sh", "-c", cmd], env=env, capture_output=True, text=True, timeout=900
            )
            assert r.returncode == 0, (
                f"{s.where}: `{s.text}` exited with {r.returncode}:\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
            )
    finally:
        os.chdir(old)


def _python_docs() -> list[str]:
    out = []
    for d in documents():
        steps = steps_of_markdown(d, (REPO / d).read_text())
        if any(s.kind == "python" or s.text.startswith("python") for s in steps):
            out.append(d)
    return out


@pytest.mark.parametrize("doc", _python_docs())
def test_python_in_the_docs_runs_as_written(doc: str, tmp_path: pathlib.Path) -> None:
    steps = steps_of_markdown(doc, (REPO / doc).read_text())
    run_steps(steps, tmp_path, cli_binary())


def test_python_in_the_help_runs_as_written(cli: pathlib.Path, tmp_path: pathlib.Path) -> None:
    def helptext(*args: str) -> str:
        # clap wraps at $COLUMNS when set (pytest may set it): read the help at clap's default width
        env = {**os.environ, "COLUMNS": "100"}
        return subprocess.run(
            [str(cli), *args, "--help"], capture_output=True, text=True, check=True, env=env
        ).stdout

    main = helptext()
    subs = []
    lines = iter(main.splitlines())
    for line in lines:
        if line.startswith("Commands:"):
            break
    for line in lines:
        if not line.strip():
            break
        if not re.match(r"  \S", line):
            continue  # a wrapped description, not a command
        name = line.split()[0]
        if name != "help":
            subs.append(name)
    assert len(subs) >= 5, main
    ran = 0
    for name, text in [("dasfa --help", main)] + [(f"dasfa {s} --help", helptext(s)) for s in subs]:
        steps = steps_of_help(name, text)
        if any(s.text.startswith("python") for s in steps):
            run_steps(steps, tmp_path / name.replace(" ", "_"), cli)
            ran += 1
    assert ran >= 1, "no help text shows a python command (dasfa --help did)"


def test_the_docs_hold_the_python_they_are_known_to_hold() -> None:
    """The parser finds the blocks, and every skip still matches one."""
    steps = _all_steps()
    python_docs = {s.doc for s in steps if s.kind == "python"}
    assert {"docs/python.md", "docs/simulation.md", "docs/nastran.md"} <= python_docs, python_docs
    for (doc, text), why in SKIPS.items():
        assert any(s.doc == doc and text in s.text for s in steps), f"stale skip {doc}, {text}: {why}"


def test_a_broken_snippet_is_reported(tmp_path: pathlib.Path) -> None:
    """The safety net itself: a block that continues an earlier one runs in its
    namespace; a block that fails and a failing command are reported with their line."""
    md = (
        "```python\nimport json, pathlib\nx = 2\n```\n\ntext\n\n"
        "```python\nassert x == 2\npathlib.Path('x.json').write_text(json.dumps({'x': x}))\n```\n\n"
        "```sh\npython -c \"import json; assert json.load(open('x.json'))['x'] == 2\"\n```\n"
    )
    steps = steps_of_markdown("ok.md", md)
    assert [(s.kind, s.line) for s in steps] == [("python", 2), ("python", 9), ("sh", 14)]
    run_steps(steps, tmp_path / "ok", None)
    with pytest.raises(AssertionError, match=r"bad\.md:2: the Python block fails"):
        run_steps(steps_of_markdown("bad.md", "```python\nundefined_name\n```\n"), tmp_path / "bad", None)
    with pytest.raises(AssertionError, match=r"cmd\.md:2: `python -c 'raise SystemExit\(3\)'` exited with 3"):
        run_steps(steps_of_markdown("cmd.md", "```sh\npython -c 'raise SystemExit(3)'\n```\n"), tmp_path / "cmd", None)
