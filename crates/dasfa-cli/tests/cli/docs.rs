//! The documentation runs as written (issue 10): every `dasfa` command of
//! README.md, docs/*.md and every `--help` text is run with the binary under
//! test, so a doc that drifts from the program fails here.
//!
//! What counts as a command:
//! - in a fenced block whose language is a shell (`sh`, `bash`, `shell`,
//!   `console`, `zsh`, `text` or none) and in an indented code block, and in
//!   the long help of `dasfa` and of every subcommand: each line that starts
//!   with `dasfa ` or `cargo run ... -p dasfa-cli ... -- ` (rewritten to
//!   `dasfa ...`, the build under test; `--release` is dropped). Lines ending
//!   in `\` are joined with the next; `# ...` lines are comments; when a block
//!   has `$ ` prompts, only the prompted lines are commands (the rest is their
//!   output). These must all run: placeholders (`FILE`, `[--json]`, `OUT/`)
//!   are not allowed there;
//! - an inline code span `` `dasfa ...` `` that names a file (an argument
//!   with `/` or `.`) or asks for `--help` / `--version`. A span with a
//!   placeholder (an argument in capitals such as `FILE`, `OUT/`, `NAME=DEG`,
//!   or `[`, `...`) is a synopsis and is not run; a span without a file
//!   (`dasfa build`, `dasfa reduce --verbose`) names a command or a flag.
//!
//! A command must exit with status 0, unless it is marked as failing: a
//! fenced block tagged `fails` (```` ```sh,fails ````) or a trailing comment
//! `# fails: why` on the line; it must then exit with 1 (rejected input) or 2
//! (usage error).
//!
//! Each document (and each help text) runs in a fresh temporary directory,
//! its commands in document order, so a later command can read what an
//! earlier one wrote. The directory holds a copy of the repository's
//! `examples/` and of every other repository path a command names (for a
//! file, its whole folder: a NASTRAN results file finds its deck beside it),
//! so `-o out/...` never writes into the repository. `python` lines in shell
//! blocks and the ```` ```python ```` blocks are run by the Python side
//! (crates/dasfa-py/tests/test_docs.py).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Longest a documented command may run before it counts as failed, s.
const TIMEOUT_S: u64 = 900;

/// Commands that are not run, with the reason: (source file, text the command
/// contains, why). Every entry must match a documented command, so a stale
/// entry fails the test too.
const SKIPS: &[(&str, &str, &str)] = &[];

/// One documented command.
#[derive(Debug, Clone, PartialEq)]
pub struct DocCommand {
    /// Where it is written: `docs/linear.md:97`, `dasfa reduce --help`.
    pub source: String,
    /// The command as written (continuations joined, prompt removed).
    pub written: String,
    /// The command run: `dasfa ...` (a `cargo run` prefix rewritten).
    pub run: String,
    /// The docs say it fails (exit status 1 or 2 expected).
    pub fails: bool,
}

/// A `cargo run ... -p dasfa-cli ... -- ARGS` or `dasfa ARGS` line as the
/// `dasfa ARGS` it runs; `None` for any other line.
fn as_dasfa(line: &str) -> Option<String> {
    let t = line.trim();
    if t == "dasfa" || t.starts_with("dasfa ") {
        return Some(t.to_string());
    }
    if t.starts_with("cargo run") {
        let (head, args) = t.split_once(" -- ")?;
        let words: Vec<&str> = head.split_whitespace().collect();
        let cli = words
            .windows(2)
            .any(|w| (w[0] == "-p" || w[0] == "--package") && w[1] == "dasfa-cli")
            || words.contains(&"--package=dasfa-cli")
            || words.contains(&"-pdasfa-cli");
        if cli {
            return Some(format!("dasfa {}", args.trim()));
        }
    }
    None
}

/// Removes a trailing `# comment` that is outside quotes; returns the command
/// and the comment (without `#`).
fn split_comment(line: &str) -> (&str, Option<&str>) {
    let (mut single, mut double) = (false, false);
    let b = line.as_bytes();
    for (i, &c) in b.iter().enumerate() {
        match c {
            b'\'' if !double => single = !single,
            b'"' if !single => double = !double,
            b'#' if !single && !double && (i == 0 || b[i - 1].is_ascii_whitespace()) => {
                return (line[..i].trim_end(), Some(line[i + 1..].trim()));
            }
            _ => {}
        }
    }
    (line, None)
}

/// An argument that stands for something the reader supplies: `FILE`,
/// `OUT/`, `NAME=DEG`, `<MODEL>`, `[--json]`, `CH]...`.
fn is_placeholder(word: &str) -> bool {
    let upper = word.chars().filter(|c| c.is_ascii_uppercase()).count();
    let lower = word.chars().filter(|c| c.is_ascii_lowercase()).count();
    word.contains('[')
        || word.contains("...")
        || word.starts_with('<')
        || (upper >= 2 && lower == 0)
}

/// The commands of the logical lines of one code block (continuations are
/// already joined): `(line number, text)`.
fn block_commands(
    source: &str,
    lines: &[(usize, String)],
    block_fails: bool,
    out: &mut Vec<DocCommand>,
) {
    let prompted = lines.iter().any(|(_, l)| l.trim_start().starts_with("$ "));
    for (n, l) in lines {
        let mut t = l.trim_start();
        if prompted {
            match t.strip_prefix("$ ") {
                Some(rest) => t = rest,
                None => continue,
            }
        }
        if t.starts_with('#') {
            continue;
        }
        let (cmd, comment) = split_comment(t);
        let Some(run) = as_dasfa(cmd) else { continue };
        let fails = block_fails || comment.is_some_and(|c| c.starts_with("fails"));
        out.push(DocCommand {
            source: format!("{source}:{n}"),
            written: cmd.to_string(),
            run,
            fails,
        });
    }
}

/// Joins lines ending in `\` with the next one; keeps the first line's number.
fn join_continuations<'a>(lines: impl Iterator<Item = (usize, &'a str)>) -> Vec<(usize, String)> {
    let mut out: Vec<(usize, String)> = Vec::new();
    let mut open = false;
    for (n, l) in lines {
        let (text, cont) = match l.trim_end().strip_suffix('\\') {
            Some(s) => (s.trim_end().to_string(), true),
            None => (l.trim_end().to_string(), false),
        };
        if open {
            let last = out.last_mut().expect("a continued line");
            last.1.push(' ');
            last.1.push_str(text.trim_start());
        } else {
            out.push((n, text));
        }
        open = cont;
    }
    out
}

const SHELLS: &[&str] = &["", "sh", "bash", "shell", "console", "zsh", "text"];

/// Every command of a Markdown document (`source` names it in messages).
pub fn markdown_commands(source: &str, text: &str) -> Vec<DocCommand> {
    let mut out = Vec::new();
    let lines: Vec<&str> = text.lines().collect();
    // prose lines outside fenced and indented blocks, for the inline spans
    let mut prose: Vec<(usize, &str)> = Vec::new();
    let mut i = 0;
    let mut prev_blank = true;
    while i < lines.len() {
        let l = lines[i];
        let t = l.trim_start();
        let fence = ["```", "~~~"].into_iter().find(|f| t.starts_with(f));
        if let Some(f) = fence {
            let info = t.trim_start_matches(f.chars().next().unwrap_or('`'));
            let mut tags = info.split(|c: char| c == ',' || c.is_whitespace() || c == '{');
            let lang = tags.next().unwrap_or("").trim();
            let fails = info.contains("fails");
            let start = i + 1;
            i += 1;
            while i < lines.len() && !lines[i].trim_start().starts_with(f) {
                i += 1;
            }
            if SHELLS.contains(&lang) {
                let body = (start..i).map(|k| (k + 1, lines[k]));
                block_commands(source, &join_continuations(body), fails, &mut out);
            }
            if lang == "toml" {
                toml_snippet(
                    source,
                    start + 1,
                    &lines[start..i.min(lines.len())],
                    &mut out,
                );
            }
            i += 1;
            prev_blank = false;
            continue;
        }
        if prev_blank && l.starts_with("    ") && !t.starts_with(['-', '*', '|']) {
            // an indented code block: up to the next non-indented, non-blank line
            let start = i;
            while i < lines.len() && (lines[i].starts_with("    ") || lines[i].trim().is_empty()) {
                i += 1;
            }
            let body = (start..i).map(|k| (k + 1, lines[k]));
            block_commands(source, &join_continuations(body), false, &mut out);
            let body: Vec<&str> = lines[start..i]
                .iter()
                .map(|l| l.get(4..).unwrap_or(""))
                .collect();
            toml_snippet(source, start + 1, &body, &mut out);
            prev_blank = true;
            continue;
        }
        prose.push((i + 1, l));
        prev_blank = t.is_empty();
        i += 1;
    }
    inline_commands(source, &prose, &mut out);
    out.sort_by_key(|c| line_of(&c.source));
    out
}

/// The model.toml tables a snippet may show, checked on the DASFA 2.0
/// example (which has none of them).
const SNIPPET_TABLES: &[&str] = &["[linear]", "[reduction]"];

/// A TOML block that shows one of [`SNIPPET_TABLES`] becomes a command: the
/// block appended to a copy of examples/dasfa2/model.toml, built with
/// `dasfa build` (which checks every key and channel of both tables).
fn toml_snippet(source: &str, line: usize, body: &[&str], out: &mut Vec<DocCommand>) {
    let first = body
        .iter()
        .map(|l| l.trim())
        .find(|l| !l.is_empty() && !l.starts_with('#'));
    let Some(table) = first.filter(|f| SNIPPET_TABLES.contains(f)) else {
        return;
    };
    let file = format!("examples/dasfa2/doc_snippet_{line}.toml");
    let text = body.join("\n");
    out.push(DocCommand {
        source: format!("{source}:{line}"),
        written: format!("the {table} table, appended to examples/dasfa2/model.toml"),
        run: format!(
            "cp examples/dasfa2/model.toml {file} && cat >> {file} <<'DOC_SNIPPET'\n\n{text}\nDOC_SNIPPET\ndasfa build {file} -q -o out/doc_snippet_{line}"
        ),
        fails: false,
    });
}

fn line_of(source: &str) -> usize {
    source
        .rsplit(':')
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or(0)
}

/// The runnable inline `` `dasfa ...` `` spans of the prose (spans may cross
/// a line break).
fn inline_commands(source: &str, prose: &[(usize, &str)], out: &mut Vec<DocCommand>) {
    let mut span: Option<(usize, String)> = None;
    for (n, l) in prose {
        let mut rest = *l;
        loop {
            match &mut span {
                None => match rest.find('`') {
                    // a run of backticks opens a span; one backtick is enough here
                    Some(k) => {
                        let after = &rest[k..];
                        let ticks = after.len() - after.trim_start_matches('`').len();
                        rest = &after[ticks..];
                        span = Some((*n, String::new()));
                    }
                    None => break,
                },
                Some((start, text)) => match rest.find('`') {
                    Some(k) => {
                        text.push_str(&rest[..k]);
                        let after = &rest[k..];
                        let ticks = after.len() - after.trim_start_matches('`').len();
                        rest = &after[ticks..];
                        let (start, text) = (*start, std::mem::take(text));
                        span = None;
                        inline_span(source, start, &text, out);
                    }
                    None => {
                        text.push_str(rest);
                        text.push(' ');
                        break;
                    }
                },
            }
        }
        if l.trim().is_empty() {
            span = None; // a span never crosses a paragraph
        }
    }
}

fn inline_span(source: &str, line: usize, text: &str, out: &mut Vec<DocCommand>) {
    let text = text.split_whitespace().collect::<Vec<_>>().join(" ");
    let Some(run) = as_dasfa(&text) else { return };
    let words: Vec<&str> = run.split_whitespace().skip(1).collect();
    if words.iter().any(|w| is_placeholder(w)) {
        return; // a synopsis
    }
    let names_file = words
        .iter()
        .skip(1)
        .any(|w| !w.starts_with('-') && (w.contains('/') || w.contains('.')));
    let asks_help = words
        .iter()
        .any(|w| ["--help", "-h", "--version", "-V"].contains(w));
    if names_file || asks_help {
        let (cmd, comment) = split_comment(&text);
        out.push(DocCommand {
            source: format!("{source}:{line}"),
            written: cmd.to_string(),
            run: as_dasfa(cmd).unwrap_or(run),
            fails: comment.is_some_and(|c| c.starts_with("fails")),
        });
    }
}

/// The lines of a help text's `Example:` sections (the prose around them
/// may start with the word "dasfa" too).
fn example_lines(text: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut in_example = false;
    for (k, l) in text.lines().enumerate() {
        let t = l.trim();
        if t == "Example:" || t == "Examples:" {
            in_example = true;
        } else if t.is_empty() {
            in_example = false;
        } else if in_example {
            out.push((k + 1, l));
        }
    }
    out
}

/// Every command of a help text: the lines of its `Example:` section that
/// start with `dasfa `.
pub fn help_commands(source: &str, text: &str) -> Vec<DocCommand> {
    let body = example_lines(text).into_iter();
    let mut out = Vec::new();
    for (_, l) in join_continuations(body) {
        let t = l.trim();
        let (cmd, comment) = split_comment(t);
        if let Some(run) = as_dasfa(cmd) {
            out.push(DocCommand {
                source: source.to_string(),
                written: cmd.to_string(),
                run,
                fails: comment.is_some_and(|c| c.starts_with("fails")),
            });
        }
    }
    out
}

/// Lines of a help text's `Example:` section that are not a whole command:
/// neither a command (`dasfa ...`, `python ...`) nor the continuation of one
/// ending in `\`. clap wraps long lines at the terminal width (100 columns
/// when there is none), which cuts a command in two.
pub fn broken_example_lines(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut continued = false;
    let mut last = 0;
    for (n, l) in example_lines(text) {
        let t = l.trim();
        let command = t.starts_with("dasfa ") || t.starts_with("python");
        let continues = continued && n == last + 1;
        if !command && !continues {
            out.push(l.to_string());
        }
        continued = t.ends_with('\\');
        last = n;
    }
    out
}

/// A command whose outcome differs from what the docs say.
#[derive(Debug)]
pub struct Failure {
    pub command: DocCommand,
    pub what: String,
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: `{}`\n  ran `{}`: {}",
            self.command.source, self.command.written, self.command.run, self.what
        )
    }
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn copy_tree(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        let to = dst.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_tree(&e.path(), &to);
        } else {
            std::fs::copy(e.path(), &to).unwrap();
        }
    }
}

/// Copies into `dir` every repository path the command names that is not
/// there yet (a file with its folder).
fn stage_paths(cmd: &str, dir: &Path) {
    let root = repo();
    for w in cmd.split_whitespace() {
        let w = w.trim_matches(|c| c == '\'' || c == '"');
        let w = w.split_once('=').map_or(w, |(_, v)| v);
        let first = w.split('/').next().unwrap_or("");
        if w.is_empty()
            || w.starts_with('-')
            || w.starts_with('/')
            || w.contains("..")
            || ["out", "target", ".git"].contains(&first)
        {
            continue; // not an input: outputs (out/ is ignored by git) and build files
        }
        let p = root.join(w);
        let folder = if p.is_dir() {
            Path::new(w).to_path_buf()
        } else if p.is_file() {
            Path::new(w).parent().unwrap_or(Path::new("")).to_path_buf()
        } else {
            continue;
        };
        if folder.as_os_str().is_empty() || dir.join(&folder).exists() {
            continue;
        }
        copy_tree(&root.join(&folder), &dir.join(&folder));
    }
}

/// Runs `cmd` with `sh -c` in `dir`, the binary under test first on PATH.
fn run_one(c: &DocCommand, dir: &Path) -> Option<Failure> {
    stage_paths(&c.run, dir);
    let bin = Path::new(env!("CARGO_BIN_EXE_dasfa"));
    let path = std::env::var_os("PATH").unwrap_or_default();
    let mut paths = vec![bin.parent().unwrap().to_path_buf()];
    paths.extend(std::env::split_paths(&path));
    let log = dir.join(".doc-command-output");
    let stdout = std::fs::File::create(&log).unwrap();
    let stderr = stdout.try_clone().unwrap();
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(&c.run)
        .current_dir(dir)
        .env("PATH", std::env::join_paths(paths).unwrap())
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(stderr)
        .spawn()
        .unwrap();
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if start.elapsed() > Duration::from_secs(TIMEOUT_S) {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let output = std::fs::read_to_string(&log).unwrap_or_default();
    let _ = std::fs::remove_file(&log);
    let tail: Vec<&str> = output.lines().rev().take(12).collect();
    let tail: String = tail.into_iter().rev().collect::<Vec<_>>().join("\n    ");
    let what = match status.map(|s| s.code()) {
        None => format!("still running after {TIMEOUT_S} s"),
        Some(Some(0)) if !c.fails => return None,
        Some(Some(1 | 2)) if c.fails => return None,
        Some(code) => format!(
            "exit status {}, expected {}; output:\n    {tail}",
            code.map_or("none (signal)".into(), |k| k.to_string()),
            if c.fails { "1 or 2" } else { "0" }
        ),
    };
    Some(Failure {
        command: c.clone(),
        what,
    })
}

/// Runs the commands of one document in order in a fresh copy of examples/.
pub fn run_document(cmds: &[DocCommand]) -> Vec<Failure> {
    let dir = tempfile::tempdir().unwrap();
    copy_tree(&repo().join("examples"), &dir.path().join("examples"));
    cmds.iter().filter_map(|c| run_one(c, dir.path())).collect()
}

fn help_text(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_dasfa"))
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "dasfa {args:?}");
    String::from_utf8(o.stdout).unwrap()
}

/// The subcommands `dasfa --help` lists (without `help`).
fn subcommands() -> Vec<String> {
    let h = help_text(&["--help"]);
    h.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter(|l| !l.starts_with("   ")) // a wrapped description
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_string)
        .collect()
}

/// The documents: README.md and docs/*.md, `(name relative to the repository, text)`.
fn documents() -> Vec<(String, String)> {
    let root = repo();
    let mut names = vec!["README.md".to_string()];
    let mut docs: Vec<String> = std::fs::read_dir(root.join("docs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".md"))
        .map(|n| format!("docs/{n}"))
        .collect();
    docs.sort();
    names.extend(docs);
    names
        .into_iter()
        .map(|n| {
            let t = std::fs::read_to_string(root.join(&n)).unwrap();
            (n, t)
        })
        .collect()
}

fn skipped(c: &DocCommand) -> bool {
    SKIPS
        .iter()
        .any(|(file, text, _)| c.source.starts_with(file) && c.written.contains(text))
}

#[test]
fn every_documented_command_runs_as_written() {
    let mut groups: Vec<(String, Vec<DocCommand>)> = documents()
        .iter()
        .map(|(n, t)| (n.clone(), markdown_commands(n, t)))
        .collect();
    let subs = subcommands();
    assert!(subs.len() >= 5, "dasfa --help lists {subs:?}");
    let mut helps = vec![("dasfa --help".to_string(), help_text(&["--help"]))];
    for s in &subs {
        helps.push((format!("dasfa {s} --help"), help_text(&[s, "--help"])));
    }
    for (name, text) in &helps {
        let broken = broken_example_lines(text);
        assert!(
            broken.is_empty(),
            "`{name}`: example lines cut in two (clap wraps at 100 columns; end the line in \\ \
             and continue it): {broken:?}"
        );
        let cmds = help_commands(name, text);
        assert!(!cmds.is_empty(), "`{name}` shows no example command");
        groups.push((name.clone(), cmds));
    }
    // the parser found the commands the docs are known to hold
    let count = |f: &str| groups.iter().find(|g| g.0 == f).map_or(0, |g| g.1.len());
    for f in [
        "README.md",
        "docs/user-guide.md",
        "docs/reduction.md",
        "docs/linear.md",
    ] {
        assert!(count(f) >= 1, "no command found in {f}");
    }
    let all: Vec<&DocCommand> = groups.iter().flat_map(|g| &g.1).collect();
    for (file, text, why) in SKIPS {
        assert!(
            all.iter()
                .any(|c| c.source.starts_with(file) && c.written.contains(text)),
            "stale skip ({file}, `{text}`: {why}): no such command"
        );
    }
    let mut failures = Vec::new();
    let mut ran = 0;
    for (_, cmds) in &groups {
        let cmds: Vec<DocCommand> = cmds.iter().filter(|c| !skipped(c)).cloned().collect();
        ran += cmds.len();
        failures.extend(run_document(&cmds));
    }
    assert!(
        failures.is_empty(),
        "{} of {ran} documented commands do not do what the docs say:\n{}",
        failures.len(),
        failures
            .iter()
            .map(|f| f.to_string())
            .collect::<Vec<_>>()
            .join("\n")
    );
}

#[test]
fn the_parser_finds_commands_and_skips_synopses() {
    let md = "\
Intro `dasfa build examples/dasfa1/model.toml -o out/x` and `dasfa inspect FILE [--json]`,
`dasfa reduce --verbose`, `dasfa reduce examples/dasfa2/model.toml
--order 26`, `dasfa --help`.

```sh
# a comment
cargo run --release -p dasfa-cli -- build examples/dasfa2/model.toml \\
    -o out/a
python examples/python_quickstart.py
dasfa build nosuch.toml   # fails: no such file
```

```toml
dasfa = 1
```

```console
$ dasfa --version
dasfa 0.1.0
```

```sh,fails
dasfa frobnicate
```

    dasfa reduce examples/dasfa2/model.toml --order 12
";
    let c = markdown_commands("x.md", md);
    let runs: Vec<(&str, &str, bool)> = c
        .iter()
        .map(|c| (c.source.as_str(), c.run.as_str(), c.fails))
        .collect();
    assert_eq!(
        runs,
        [
            (
                "x.md:1",
                "dasfa build examples/dasfa1/model.toml -o out/x",
                false
            ),
            (
                "x.md:2",
                "dasfa reduce examples/dasfa2/model.toml --order 26",
                false
            ),
            ("x.md:3", "dasfa --help", false),
            (
                "x.md:7",
                "dasfa build examples/dasfa2/model.toml -o out/a",
                false
            ),
            ("x.md:10", "dasfa build nosuch.toml", true),
            ("x.md:18", "dasfa --version", false),
            ("x.md:23", "dasfa frobnicate", true),
            (
                "x.md:26",
                "dasfa reduce examples/dasfa2/model.toml --order 12",
                false
            ),
        ]
    );
    let h = "dasfa linearizes.\n\nExample:\n    dasfa linearize examples/dasfa2/model.toml \\\n        --angle array_py=30 -o out/\n";
    let c = help_commands("dasfa linearize --help", h);
    assert_eq!(c.len(), 1);
    assert_eq!(
        c[0].run,
        "dasfa linearize examples/dasfa2/model.toml --angle array_py=30 -o out/"
    );
}

#[test]
fn a_wrapped_help_example_is_found() {
    let h = "Example:\n    dasfa reduce examples/dasfa2/model.toml --method balanced \\\n        --order 20\n    dasfa reduce examples/dasfa2/model.toml --order 12 --input\n    force_z@array_py:106\n\nExit codes: 0\n";
    assert_eq!(broken_example_lines(h), ["    force_z@array_py:106"]);
}

#[test]
fn a_broken_documented_command_is_reported() {
    // The safety net itself: a doc whose command fails, one that says a
    // command fails when it does not, and one that writes outside its copy.
    let md = "\
```sh
dasfa build examples/dasfa1/model.toml -o out/one
dasfa reduce examples/dasfa1/model.toml --order 12 --input force_z@array_py:108
dasfa --version   # fails: it does not
dasfa build examples/nosuch.toml -o out/two   # fails: no such model
```

```toml
[linear]
inputs = [\"force_z@array_py:1012\"]
```
";
    let cmds = markdown_commands("broken.md", md);
    assert_eq!(cmds.len(), 5);
    let f = run_document(&cmds);
    let bad: Vec<&str> = f.iter().map(|f| f.command.source.as_str()).collect();
    assert_eq!(bad, ["broken.md:3", "broken.md:4", "broken.md:9"], "{f:?}");
    assert!(f[2].to_string().contains("array_py:1012"), "{}", f[2]);
    assert!(f[0].what.contains("exit status 1"), "{}", f[0]);
    assert!(f[0].to_string().contains("array_py:108"), "{}", f[0]);
    assert!(
        !repo().join("out/one").exists(),
        "the doc command wrote into the repository"
    );
}
