//! Running the perception sidecar (`python -m ldcore.perception`) on a photo, as a subprocess
//! with a timeout, and its face detector on the partial paintings of an evaluation
//! ([`FaceDetector::start`]: one `face detect -` process, started before the plan is replayed
//! and fed each partial painting as it is drawn, so its start, model load and detections
//! overlap the replay). The interpreter comes from `--python`, `LD_PYTHON`, or the project's
//! virtual environment (`.venv` beside the checkout or the working folder), else `python3`.

use std::ffi::OsString;
use std::io::{BufRead, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow};
use clap::Args;

use ld_core::evaluation::face::onset_at;
use ld_core::evaluation::{FaceBox, FaceOnset};
use ld_core::render::RgbImage;
use ld_core::{Limits, Scene};

use crate::BadInput;

/// The perception sidecar misbehaved (crashed, hung, printed garbage, wrote a broken scene):
/// one line naming it and what it did; exit code 3.
#[derive(Debug)]
pub struct SidecarFault(pub String);

impl std::fmt::Display for SidecarFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "perception sidecar: {}", self.0)
    }
}

impl std::error::Error for SidecarFault {}

fn fault(what: String) -> anyhow::Error {
    SidecarFault(what).into()
}

/// Checks `photo` (an image, within the pixel budget, decodable), runs the sidecar on it and
/// reads the scene it wrote to `scene_out` within `limits`. A scene the sidecar wrote that
/// breaks contract 1 is the sidecar's fault, not the user's.
pub fn perceive_scene(
    photo: &Path,
    scene_out: &Path,
    args: &PerceptionArgs,
    limits: &Limits,
    interactive: bool,
) -> anyhow::Result<(Scene, serde_json::Value)> {
    check_timeout(args)?;
    ld_core::photo::check_photo(photo, limits)?;
    let summary = perceive(photo, scene_out, args, interactive)?;
    let scene = Scene::read_npz_within(scene_out, limits).map_err(|e| {
        let _ = std::fs::remove_file(scene_out);
        fault(format!("wrote a scene.npz that cannot be used ({e})"))
    })?;
    Ok((scene, summary))
}

/// Options of the perception step.
#[derive(Debug, Args, Clone)]
pub struct PerceptionArgs {
    /// Python interpreter with `ldcore` (default: $LD_PYTHON, the project's .venv, python3).
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// Segmentation backend: auto, classic, person, mask2former, detectron2.
    #[arg(long, default_value = "auto")]
    pub seg: String,
    /// Depth backend: auto, classic, midas, depth-anything.
    #[arg(long, default_value = "auto")]
    pub depth: String,
    /// Folder of local model weights (also $LD_MODELS_DIR).
    #[arg(long)]
    pub models_dir: Option<PathBuf>,
    /// Device for model backends: auto, cpu, cuda, mps.
    #[arg(long, default_value = "auto")]
    pub device: String,
    /// Give up on the perception step after this many seconds.
    #[arg(long, default_value_t = 900.0)]
    pub perception_timeout_s: f64,
}

/// Checkouts that may hold `.venv` and `py/python`: the working folder and the folder three
/// levels above the executable (`target/release/ld-cli`).
fn project_roots() -> Vec<PathBuf> {
    let mut roots = Vec::new();
    if let Ok(cwd) = std::env::current_dir() {
        roots.push(cwd);
    }
    if let Some(root) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent()?.parent()?.parent().map(Path::to_path_buf))
    {
        roots.push(root);
    }
    roots
}

/// The interpreter: `given` (`--python`), else `LD_PYTHON`, else a project's `.venv`, else
/// `python3`.
pub fn interpreter(given: Option<&PathBuf>) -> PathBuf {
    if let Some(p) = given {
        return p.clone();
    }
    if let Some(p) = std::env::var_os("LD_PYTHON").filter(|p| !p.is_empty()) {
        return PathBuf::from(p);
    }
    for root in project_roots() {
        let venv = root.join(".venv/bin/python");
        if venv.is_file() {
            return venv;
        }
    }
    PathBuf::from("python3")
}

fn check_timeout(args: &PerceptionArgs) -> anyhow::Result<()> {
    if args.perception_timeout_s.is_finite() && args.perception_timeout_s > 0.0 {
        return Ok(());
    }
    Err(BadInput(format!(
        "--perception-timeout-s must be positive, got {}",
        args.perception_timeout_s
    ))
    .into())
}

/// Runs the sidecar: `photo` → `scene_out`. Returns the sidecar's JSON summary.
pub fn perceive(
    photo: &Path,
    scene_out: &Path,
    args: &PerceptionArgs,
    interactive: bool,
) -> anyhow::Result<serde_json::Value> {
    check_timeout(args)?;
    let mut argv: Vec<OsString> = vec![photo.into(), "-o".into(), scene_out.into()];
    for a in [
        "--seg",
        &args.seg,
        "--depth",
        &args.depth,
        "--device",
        &args.device,
        "--json",
        "--quiet",
    ] {
        argv.push(a.into());
    }
    if let Some(m) = &args.models_dir {
        argv.push("--models-dir".into());
        argv.push(m.into());
    }
    let call = SidecarCall {
        python: interpreter(args.python.as_ref()),
        timeout_s: args.perception_timeout_s,
        spinner: "perception",
        bad_input: "perception: ",
        cleanup: Some(scene_out),
    };
    let summary = call.run(&argv, interactive)?;
    if !scene_out.is_file() {
        return Err(fault(format!(
            "exited cleanly but wrote no {}",
            scene_out.display()
        )));
    }
    Ok(summary)
}

/// One run of `python -m ldcore.perception ARGS…`: which interpreter, how long it may take,
/// the spinner's label, what a bad-input message (exit 2) starts with, and a file to remove
/// when it fails.
#[derive(Debug)]
pub struct SidecarCall<'a> {
    pub python: PathBuf,
    pub timeout_s: f64,
    pub spinner: &'a str,
    pub bad_input: &'a str,
    pub cleanup: Option<&'a Path>,
}

/// A thread reading `pipe` to its end.
fn read_all(mut pipe: impl Read + Send + 'static) -> JoinHandle<String> {
    std::thread::spawn(move || {
        let mut s = String::new();
        let _ = pipe.read_to_string(&mut s);
        s
    })
}

/// How a sidecar run ended.
#[derive(Debug)]
pub struct Finished {
    /// The exit code; `None` when killed by a signal.
    pub code: Option<i32>,
    /// The exit status, as the system words it.
    pub status: String,
    pub stdout: String,
    /// The last line on stderr, without the sidecar's prefix.
    pub message: String,
}

impl SidecarCall<'_> {
    /// Runs the sidecar with `argv` after `-m ldcore.perception`; returns the JSON summary
    /// (the last JSON object on stdout). Exit 2 is the user's bad input ([`BadInput`], its
    /// one line); any other failure is a [`SidecarFault`].
    pub fn run(&self, argv: &[OsString], interactive: bool) -> anyhow::Result<serde_json::Value> {
        let finished = self.wait(argv, interactive)?;
        self.summary(finished)
    }

    /// Starts the sidecar with `argv` (after `-m ldcore.perception`), its stdin `stdin`, its
    /// stdout and stderr piped. An interpreter that cannot start is a plain error.
    fn spawn(&self, argv: &[OsString], stdin: Stdio) -> anyhow::Result<Child> {
        let python = &self.python;
        let mut cmd = Command::new(python);
        cmd.args(["-m", "ldcore.perception"]).args(argv);
        // A development checkout: make its `ldcore` bindings and the sidecar (the separate
        // distribution in py/perception) importable without installing them.
        if let Some(root) = project_roots().into_iter().find(|r| {
            r.join("py/perception/src/ldcore/perception/__init__.py")
                .is_file()
        }) {
            let mut paths = vec![root.join("py/perception/src"), root.join("py/python")];
            if let Some(old) = std::env::var_os("PYTHONPATH") {
                paths.extend(std::env::split_paths(&old));
            }
            cmd.env(
                "PYTHONPATH",
                std::env::join_paths(paths).context("PYTHONPATH")?,
            );
        }
        cmd.stdin(stdin)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        cmd.spawn().map_err(|e| {
            anyhow!(
                "cannot start the perception sidecar with Python '{}': {e} (set --python or LD_PYTHON, or run `make venv`)",
                python.display()
            )
        })
    }

    /// How a run that ended with `status` went, from its `stdout` and `stderr`: an
    /// interpreter without `ldcore` is a plain error.
    fn finished(
        &self,
        status: ExitStatus,
        stdout: String,
        stderr: &str,
    ) -> anyhow::Result<Finished> {
        let message = stderr
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .map(|l| {
                l.trim()
                    .trim_start_matches("ldcore.perception: ")
                    .trim_start_matches("error: ")
                    .to_string()
            })
            .unwrap_or_else(|| format!("exit status {status}"));
        if status.code() != Some(0)
            && (stderr.contains("No module named ldcore")
                || stderr.contains("No module named 'ldcore'"))
        {
            return Err(anyhow!(
                "Python '{}' has no ldcore package (pip install ./py, or run from the checkout after `make venv`)",
                self.python.display()
            ));
        }
        Ok(Finished {
            code: status.code(),
            status: status.to_string(),
            stdout,
            message,
        })
    }

    /// Waits for `child` until `deadline`, killing it then (a [`SidecarFault`]); its exit
    /// status. `spinner` ticks meanwhile.
    fn wait_until(
        &self,
        child: &mut Child,
        deadline: Instant,
        spinner: &indicatif::ProgressBar,
    ) -> anyhow::Result<ExitStatus> {
        loop {
            if let Some(status) = child
                .try_wait()
                .context("waiting for the perception sidecar")?
            {
                return Ok(status);
            }
            if Instant::now() >= deadline {
                let _ = child.kill();
                let _ = child.wait();
                if let Some(p) = self.cleanup {
                    let _ = std::fs::remove_file(p);
                }
                return Err(fault(format!(
                    "still running after {} s, killed (raise --perception-timeout-s)",
                    self.timeout_s
                )));
            }
            spinner.tick();
            // Short: the sidecar's end is noticed within 5 ms.
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Starts the sidecar with `argv` and waits for it (within the timeout): its exit code,
    /// stdout and last stderr line. An interpreter that cannot start or has no `ldcore` is a
    /// plain error; a timeout a [`SidecarFault`].
    pub fn wait(&self, argv: &[OsString], interactive: bool) -> anyhow::Result<Finished> {
        let mut child = self.spawn(argv, Stdio::null())?;
        let out_reader = read_all(child.stdout.take().context("sidecar stdout")?);
        let err_reader = read_all(child.stderr.take().context("sidecar stderr")?);
        let spinner = crate::progress::spinner(interactive, self.spinner);
        let deadline = Instant::now() + Duration::from_secs_f64(self.timeout_s);
        let status = self.wait_until(&mut child, deadline, &spinner)?;
        spinner.finish_and_clear();
        let stdout = out_reader.join().unwrap_or_default();
        let stderr = err_reader.join().unwrap_or_default();
        self.finished(status, stdout, &stderr)
    }

    /// The JSON summary of a finished run, or the error its exit code stands for (see
    /// [`SidecarCall::run`]).
    pub fn summary(&self, finished: Finished) -> anyhow::Result<serde_json::Value> {
        let cleanup = || {
            if let Some(p) = self.cleanup {
                let _ = std::fs::remove_file(p);
            }
        };
        let Finished {
            code,
            status,
            stdout,
            message,
        } = finished;
        match code {
            Some(0) => {}
            Some(2) => return Err(BadInput(format!("{}{message}", self.bad_input)).into()),
            Some(code) => {
                cleanup();
                return Err(fault(format!("failed with exit code {code}: {message}")));
            }
            None => {
                cleanup();
                return Err(fault(format!("crashed ({status}): {message}")));
            }
        }
        let Some(summary) = stdout
            .lines()
            .rev()
            .find_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
            .filter(serde_json::Value::is_object)
        else {
            cleanup();
            let shown: String = stdout.trim().chars().take(60).collect();
            return Err(fault(format!(
                "exited cleanly but printed no JSON summary (stdout: {shown:?})"
            )));
        };
        Ok(summary)
    }
}

/// Where the face detector runs: the sidecar's interpreter and models folder.
#[derive(Debug, Clone, Default)]
pub struct FaceDetector {
    /// `--python` (default: [`interpreter`]'s choice).
    pub python: Option<PathBuf>,
    /// `--models-dir` (default: the sidecar's models dirs).
    pub models_dir: Option<PathBuf>,
}

/// How long a face detector may work on one evaluation (or comparison) in all.
const FACE_TIMEOUT_S: f64 = 600.0;

/// Writes one frame of the sidecar's `face detect -` stream: width and height (px) as
/// little-endian `u32`, then the RGB bytes, row-major. The sidecar reads the same
/// (`ldcore.perception.face.FRAME_HEADER`).
fn write_frame(out: &mut impl Write, image: &RgbImage) -> std::io::Result<()> {
    let side =
        |v: usize| u32::try_from(v).map_err(|_| std::io::Error::other("a frame side beyond u32"));
    out.write_all(&side(image.width_px)?.to_le_bytes())?;
    out.write_all(&side(image.height_px)?.to_le_bytes())?;
    out.write_all(&image.data)
}

impl FaceDetector {
    /// Starts the detector (`face detect -`) at once: it loads while the caller replays the
    /// plan and shows it the frames ([`FaceSession::show`]). A detector that cannot start here
    /// (no Python) gives a session whose onsets are [`FaceOnset::no_detector`].
    pub fn start(&self) -> FaceSession {
        let mut argv: Vec<OsString> = vec!["face".into(), "detect".into(), "-".into()];
        if let Some(m) = &self.models_dir {
            argv.push("--models-dir".into());
            argv.push(m.into());
        }
        let call = SidecarCall {
            python: interpreter(self.python.as_ref()),
            timeout_s: FACE_TIMEOUT_S,
            spinner: "faces",
            bad_input: "face detector: ",
            cleanup: None,
        };
        let state = match call.spawn(&argv, Stdio::piped()) {
            Ok(child) => match Running::new(call, child) {
                Ok(r) => Session::Running(Box::new(r)),
                Err(e) => Session::Unavailable(e.to_string()),
            },
            Err(e) => Session::Unavailable(e.to_string()),
        };
        FaceSession { state }
    }
}

/// A face detector at work (see [`FaceDetector::start`]): frames go in with
/// [`FaceSession::show`], the photo's and each point's boxes come back as a face onset with
/// [`FaceSession::onset`], [`FaceSession::finish`] checks the sidecar ended well. One session
/// serves several evaluations in turn (`compare`'s orders): each shows its photo and points,
/// then takes its onset.
pub struct FaceSession {
    state: Session,
}

enum Session {
    /// The detector cannot run here: why.
    Unavailable(String),
    Running(Box<Running>),
}

/// The sidecar's process and the threads feeding it and reading it.
struct Running {
    call: SidecarCall<'static>,
    child: Child,
    /// Frames for the writer thread; `None` once the stream is closed.
    frames: Option<mpsc::Sender<RgbImage>>,
    /// stdout, a line at a time; disconnected at its end.
    lines: mpsc::Receiver<String>,
    stderr: Option<JoinHandle<String>>,
    /// stdout lines that are not answers (the summary at the end).
    other: Vec<String>,
    shown: usize,
    answered: usize,
    deadline: Instant,
}

/// What the next stdout line of the detector is.
enum Next {
    Line(String),
    /// stdout ended: the sidecar has exited (or is exiting).
    Ended,
}

impl Running {
    fn new(call: SidecarCall<'static>, mut child: Child) -> anyhow::Result<Self> {
        let mut stdin = child.stdin.take().context("sidecar stdin")?;
        let stdout = child.stdout.take().context("sidecar stdout")?;
        let stderr = read_all(child.stderr.take().context("sidecar stderr")?);
        let (frames, queued) = mpsc::channel::<RgbImage>();
        // Unbounded: the replay never waits for the detector; a sidecar that stopped reading
        // (it exited) ends the writer, and the frames left are dropped.
        std::thread::spawn(move || {
            for image in queued {
                if write_frame(&mut stdin, &image).is_err() {
                    break;
                }
            }
        });
        let (line_out, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if line_out.send(line).is_err() {
                    break;
                }
            }
        });
        Ok(Self {
            call,
            child,
            frames: Some(frames),
            lines,
            stderr: Some(stderr),
            other: Vec::new(),
            shown: 0,
            answered: 0,
            deadline: Instant::now() + Duration::from_secs_f64(FACE_TIMEOUT_S),
        })
    }

    fn timed_out(&mut self) -> anyhow::Error {
        let _ = self.child.kill();
        fault(format!(
            "face detect still running after {FACE_TIMEOUT_S} s, killed"
        ))
    }

    fn next(&mut self) -> anyhow::Result<Next> {
        let left = self.deadline.saturating_duration_since(Instant::now());
        match self.lines.recv_timeout(left) {
            Ok(line) => Ok(Next::Line(line)),
            Err(mpsc::RecvTimeoutError::Disconnected) => Ok(Next::Ended),
            Err(mpsc::RecvTimeoutError::Timeout) => Err(self.timed_out()),
        }
    }

    /// The sidecar's end, once its stdout has ended: how it went ([`SidecarCall::finished`]).
    fn ended(&mut self) -> anyhow::Result<Finished> {
        self.frames = None;
        let status = self.call.wait_until(
            &mut self.child,
            self.deadline,
            &indicatif::ProgressBar::hidden(),
        )?;
        let stderr = self
            .stderr
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        self.call
            .finished(status, std::mem::take(&mut self.other).join("\n"), &stderr)
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        // A session given up (an error elsewhere) leaves no detector behind.
        self.frames = None;
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl FaceSession {
    /// Hands the detector the next frame (the writer sends it while the caller goes on).
    pub fn show(&mut self, image: RgbImage) {
        if let Session::Running(r) = &mut self.state {
            r.shown += 1;
            if let Some(f) = &r.frames {
                let _ = f.send(image);
            }
        }
    }

    /// The face onset from the detector's answers for the photo and the partial paintings at
    /// `points` shown since the last onset ([`onset_at`]). A detector that cannot run here
    /// (no model: exit 1; no `ldcore`) gives [`FaceOnset::no_detector`] with the reason; one
    /// that misbehaves (dies, prints garbage, answers out of turn) is a [`SidecarFault`].
    pub fn onset(&mut self, points: &[(f64, usize)]) -> anyhow::Result<FaceOnset> {
        let r = match &mut self.state {
            Session::Unavailable(why) => return Ok(FaceOnset::no_detector(why.clone())),
            Session::Running(r) => r,
        };
        let mut boxes = Vec::with_capacity(points.len() + 1);
        while boxes.len() < points.len() + 1 {
            let line = match r.next()? {
                Next::Line(line) => line,
                Next::Ended => return self.ended_early(),
            };
            if !line.contains("\"image\"") {
                r.other.push(line);
                continue;
            }
            let row: FaceLine = serde_json::from_str(&line)
                .map_err(|e| fault(format!("face detect printed {line:?} ({e})")))?;
            if row.image != r.answered || r.answered >= r.shown {
                return Err(fault(format!(
                    "face detect answered for image {} where image {} of {} shown was due",
                    row.image, r.answered, r.shown
                )));
            }
            let found = row
                .faces
                .iter()
                .map(|v| FaceBox::from_values(v))
                .collect::<Option<Vec<_>>>()
                .ok_or_else(|| fault(format!("face detect printed a bad box in {line:?}")))?;
            boxes.push(found);
            r.answered += 1;
        }
        Ok(onset_at(points, &boxes)?)
    }

    /// The detector's stdout ended before it answered for every frame shown: no detector here
    /// (exit 1, or no `ldcore`), or a fault.
    fn ended_early(&mut self) -> anyhow::Result<FaceOnset> {
        let Session::Running(r) = &mut self.state else {
            return Err(anyhow!("the face detector is not running"));
        };
        let (answered, shown) = (r.answered, r.shown);
        let finished = match r.ended() {
            Ok(f) => f,
            Err(e) if e.downcast_ref::<SidecarFault>().is_none() => {
                return Ok(self.unavailable(e.to_string()));
            }
            Err(e) => return Err(e),
        };
        if finished.code == Some(1) {
            return Ok(self.unavailable(finished.message));
        }
        r.call.summary(finished)?;
        Err(fault(format!(
            "face detect answered for {answered} of {shown} images"
        )))
    }

    fn unavailable(&mut self, why: String) -> FaceOnset {
        let onset = FaceOnset::no_detector(why.clone());
        self.state = Session::Unavailable(why);
        onset
    }

    /// Closes the stream and checks the sidecar ended well: exit 0, its JSON summary, no
    /// answers beyond the frames shown.
    pub fn finish(mut self) -> anyhow::Result<()> {
        let Session::Running(r) = &mut self.state else {
            return Ok(());
        };
        // The writer sends what is queued, then closes stdin; the sidecar then ends.
        r.frames = None;
        loop {
            match r.next()? {
                Next::Ended => break,
                Next::Line(line) if line.contains("\"image\"") => {
                    return Err(fault(format!(
                        "face detect answered beyond the {} images shown: {line:?}",
                        r.shown
                    )));
                }
                Next::Line(line) => r.other.push(line),
            }
        }
        let finished = r.ended()?;
        r.call.summary(finished)?;
        Ok(())
    }
}

/// One line of `face detect`'s output.
#[derive(Debug, serde::Deserialize)]
struct FaceLine {
    image: usize,
    faces: Vec<Vec<f64>>,
}
