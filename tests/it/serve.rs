//! `modeplan serve` from the outside: one answer per input line, in order,
//! through a long stream of good and bad lines, with flat memory; and the
//! README's Python loop run as written.
#![cfg(feature = "sim")]
use std::io::{BufRead, BufReader, Read, Write};
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use serde_json::{json, Value};

use crate::cli::{reach_model, scratch};

/// Lines fed to the server.
const LINES: usize = 1000;
/// Answers read before the first memory reading.
const WARMUP: usize = 100;
/// Largest growth of the resident set from that reading to the end.
const MAX_GROWTH_KIB: u64 = 16 * 1024;
/// A horizon-20 Reach state: grip x, y, z and its velocity.
const START: [f64; 6] = [1.342, 0.749, 0.535, 0.0, 0.0, 0.0];

/// A one-goal Reach problem: the grip at `goal` at step 19.
fn reach_problem(goal: [f64; 3]) -> Value {
    json!({
        "format": "modeplan.problem/1",
        "horizon": 20,
        "initial": START,
        "goals": [{"t": 19, "features": [0, 1, 2], "value": goal}],
        "search": {"sequence": [0]}
    })
}

/// A bad line (as bytes: one is not UTF-8) and a piece its error must name.
fn bad_line(kind: usize) -> (Vec<u8>, &'static str) {
    let good = reach_problem([1.4, 0.7, 0.6]);
    let with = |key: &str, v: Value| {
        let mut p = good.clone();
        p[key] = v;
        p.to_string()
    };
    let (line, reason) = match kind {
        0 => (
            r#"{"format": "modeplan.problem/1", "horizon": 20,,}"#.to_string(),
            "not valid JSON",
        ),
        1 => {
            let text = good.to_string();
            (text[..text.len() / 2].to_string(), "not valid JSON")
        }
        2 => (
            with("format", json!("modeplan.problem/2")),
            "got \"modeplan.problem/2\"",
        ),
        3 => (with("warm_start", json!(vec![START; 19])), "warm_start"),
        4 => (with("warm_start", json!(vec![[0.0; 5]; 20])), "warm_start[0]"),
        5 => (
            with("initial", json!([1.342, "NaN", 0.535, 0, 0, 0])),
            "invalid type",
        ),
        6 => (good.to_string().replace("0.749", "NaN"), "not valid JSON"),
        7 => (String::new(), "empty line"),
        8 => (" \t ".to_string(), "empty line"),
        9 => (with("horizon", json!(1_000_000_000u64)), "problem too large"),
        10 => (with("search", json!({"sequence": [0, 7]})), "names mode 7"),
        11 => (
            with(
                "goals",
                json!([{"t": 19, "features": [0], "value": [5.0]},
                       {"t": 19, "features": [0], "value": [-5.0]}]),
            ),
            "no feasible plan",
        ),
        12 => (
            with("initial", json!([1.342, 0.749, 0.535])),
            "the model has 6 features",
        ),
        13 => (
            with("goals", json!([{"t": 25, "features": [0], "value": [1.0]}])),
            "goals[0]",
        ),
        14 => (
            "42".to_string(),
            "a planning problem is a JSON object, got a number",
        ),
        _ => return (vec![0xff, b'{', 0xfe], "UTF-8"),
    };
    (line.into_bytes(), reason)
}
const BAD_KINDS: usize = 16;

/// What the answer to one line must be.
enum Expect {
    /// A plan reaching this goal from [`START`].
    Plan([f64; 3]),
    /// An error naming this.
    Error(&'static str),
}

/// Waits for `child` on a thread and kills it after `limit`, so that a
/// protocol that hangs (an answer never written or never flushed) fails
/// the test instead of hanging it. The thread gives the exit status and
/// whether it had to kill.
fn reap(mut child: Child, limit: Duration) -> JoinHandle<(ExitStatus, bool)> {
    let start = Instant::now();
    thread::spawn(move || loop {
        if let Some(status) = child.try_wait().expect("the child's status") {
            return (status, false);
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            return (child.wait().expect("the killed child's status"), true);
        }
        thread::sleep(Duration::from_millis(5));
    })
}

/// Reads a pipe to its end on a thread.
fn drain(mut pipe: impl Read + Send + 'static) -> JoinHandle<String> {
    thread::spawn(move || {
        let mut text = String::new();
        let _ = pipe.read_to_string(&mut text);
        text
    })
}

/// The resident set of a live process, in KiB (Linux only).
fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Checks a plan answer against its goal; its states, for a warm start.
fn check_plan(i: usize, answer: &Value, goal: [f64; 3]) -> Value {
    assert_eq!(answer["format"], "modeplan.plan/1", "line {i}: {answer}");
    let states = answer["states"]
        .as_array()
        .unwrap_or_else(|| panic!("line {i}: {answer}"));
    assert_eq!(states.len(), 20, "line {i}");
    let row = |t: usize| -> Vec<f64> {
        let r = states[t]
            .as_array()
            .unwrap_or_else(|| panic!("line {i}: row {t}"));
        assert_eq!(r.len(), 6, "line {i}: row {t}");
        r.iter().map(|v| v.as_f64().unwrap()).collect()
    };
    let (first, last) = (row(0), row(19));
    let starts = first.iter().zip(START).all(|(x, s)| (x - s).abs() < 1e-6);
    assert!(starts, "line {i}: starts at {first:?}");
    let reaches = last.iter().zip(goal).all(|(x, g)| (x - g).abs() < 1e-4);
    assert!(reaches, "line {i}: ends at {last:?}, goal {goal:?}");
    answer["states"].clone()
}

#[test]
fn serve_answers_every_line_in_order_with_flat_memory() {
    let dir = scratch("serve-stream");
    reach_model(&dir);
    let started = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_modeplan"))
        .args(["serve", "--model", "model.json"])
        .current_dir(&dir)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("modeplan serve starts");
    let pid = child.id();
    let mut stdin = std::io::BufWriter::new(child.stdin.take().unwrap());
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let stderr = drain(child.stderr.take().unwrap());
    let exited = reap(child, Duration::from_secs(120));
    // Lines 5j + 4 are bad, 5j + 1 repeat line 5j with its answer's states
    // as warm start, the rest are fresh goals within 0.15 of the start.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut lines = Vec::with_capacity(LINES);
    let mut expect = Vec::with_capacity(LINES);
    for i in 0..LINES {
        if i % 5 == 4 {
            let (line, reason) = bad_line((i / 5) % BAD_KINDS);
            lines.push(line);
            expect.push(Expect::Error(reason));
        } else if i % 5 == 1 {
            let Expect::Plan(goal) = expect[i - 1] else {
                unreachable!()
            };
            lines.push(Vec::new()); // written with the warm start below
            expect.push(Expect::Plan(goal));
        } else {
            let goal = [0, 1, 2].map(|f| START[f] + rng.random_range(-0.15..0.15) / 3f64.sqrt());
            lines.push(reach_problem(goal).to_string().into_bytes());
            expect.push(Expect::Plan(goal));
        }
    }
    // The writer waits for an answer's states before a warm-started line,
    // and keeps standard input open until the last reading of memory.
    let (states_tx, states_rx) = mpsc::channel::<(usize, Value)>();
    let (done_tx, done_rx) = mpsc::channel::<()>();
    let writer = {
        let lines = lines.clone();
        let goals: Vec<Option<[f64; 3]>> = expect
            .iter()
            .map(|e| match e {
                Expect::Plan(g) => Some(*g),
                Expect::Error(_) => None,
            })
            .collect();
        thread::spawn(move || {
            for (i, line) in lines.iter().enumerate() {
                if i % 5 == 1 {
                    stdin.flush().unwrap();
                    let states = loop {
                        let (j, s) = states_rx.recv().expect("the answer before a warm start");
                        if j == i - 1 {
                            break s;
                        }
                    };
                    let mut p = reach_problem(goals[i].unwrap());
                    p["warm_start"] = states;
                    writeln!(stdin, "{p}").unwrap();
                } else {
                    stdin.write_all(line).unwrap();
                    stdin.write_all(b"\n").unwrap();
                }
            }
            stdin.flush().unwrap();
            let _ = done_rx.recv();
            // Dropping standard input ends the server's input.
        })
    };
    let mut rss = Vec::new();
    let mut errors = 0;
    for (i, e) in expect.iter().enumerate() {
        let mut line = String::new();
        let n = stdout.read_line(&mut line).unwrap();
        assert!(
            n > 0 && line.ends_with('\n'),
            "no answer to line {i} (the server hung, was killed or exited)"
        );
        let answer: Value =
            serde_json::from_str(&line).unwrap_or_else(|err| panic!("answer {i} is not JSON: {err}: {line}"));
        match e {
            Expect::Plan(goal) => {
                let states = check_plan(i, &answer, *goal);
                let _ = states_tx.send((i, states));
            }
            Expect::Error(reason) => {
                errors += 1;
                let msg = answer["error"]
                    .as_str()
                    .unwrap_or_else(|| panic!("line {i}: {answer}"));
                assert!(!msg.trim().is_empty() && !msg.contains('\n'), "line {i}: {msg:?}");
                assert!(msg.contains(reason), "line {i}: expected `{reason}` in {msg:?}");
                assert_eq!(answer.as_object().unwrap().len(), 1, "line {i}: {answer}");
            }
        }
        if i + 1 == WARMUP || i + 1 == LINES {
            rss.extend(rss_kib(pid));
        }
    }
    done_tx.send(()).unwrap();
    writer.join().expect("the writer thread");
    let mut rest = String::new();
    stdout.read_line(&mut rest).unwrap();
    assert_eq!(rest, "", "output after the last answer");
    let (status, killed) = exited.join().unwrap();
    let stderr = stderr.join().unwrap();
    assert!(!killed, "killed after 120 s: {stderr}");
    assert_eq!(status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "serve: {LINES} lines answered, {errors} errors, median plan "
        )),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    println!("{LINES} lines in {:.2} s", started.elapsed().as_secs_f64());
    match rss[..] {
        [at_warmup, at_end] => {
            println!("VmRSS after {WARMUP} answers: {at_warmup} KiB, after {LINES}: {at_end} KiB");
            assert!(
                at_end.saturating_sub(at_warmup) < MAX_GROWTH_KIB,
                "resident set grew from {at_warmup} to {at_end} KiB"
            );
        }
        _ if cfg!(target_os = "linux") => panic!("no VmRSS in /proc/{pid}/status"),
        _ => println!("no /proc: memory not checked"),
    }
}

/// The first ```python block after the README's "## Planning server".
fn readme_python() -> String {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let section = readme
        .split_once("\n## Planning server")
        .expect("a Planning server section")
        .1;
    let block = section.split_once("\n```python\n").expect("a python block").1;
    block
        .split_once("\n```")
        .expect("the end of the block")
        .0
        .to_string()
        + "\n"
}

#[test]
fn serve_readme_python_loop_runs() {
    let code = readme_python();
    let dir = scratch("serve-readme");
    if Command::new("python3").arg("--version").output().is_err() {
        println!("python3 not found: skipped the README's Python loop");
        return;
    }
    reach_model(&dir);
    std::fs::write(
        dir.join("problem.json"),
        reach_problem([1.4, 0.7, 0.6]).to_string(),
    )
    .unwrap();
    std::fs::write(dir.join("loop.py"), code).unwrap();
    let mut python = Command::new("python3")
        .arg("loop.py")
        .current_dir(&dir)
        .env("MODEPLAN", env!("CARGO_BIN_EXE_modeplan"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 runs");
    let (stdout, stderr) = (
        drain(python.stdout.take().unwrap()),
        drain(python.stderr.take().unwrap()),
    );
    let (status, killed) = reap(python, Duration::from_secs(60)).join().unwrap();
    let (stdout, stderr) = (stdout.join().unwrap(), stderr.join().unwrap());
    assert!(!killed, "killed after 60 s: {stdout}{stderr}");
    assert!(status.success(), "{stdout}{stderr}");
    let distance: f64 = stdout
        .trim()
        .strip_prefix("final distance to the goal: ")
        .unwrap_or_else(|| panic!("{stdout}"))
        .parse()
        .unwrap();
    assert!(distance < 1e-4, "{stdout}");
    // One line answered per step, none of them an error.
    assert!(stderr.contains("serve: 19 lines answered, 0 errors"), "{stderr}");
}
