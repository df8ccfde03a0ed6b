//! Running the perception sidecar (`python -m ldcore.perception`) on a photo, as a subprocess
//! with a timeout, and its face detector on the partial paintings of an evaluation
//! ([`FaceDetector`]: all of them in one `.npy` stack, one process). The interpreter comes from `--python`, `LD_PYTHON`, or the project's
//! virtual environment (`.venv` beside the checkout or the working folder), else `python3`.

use std::ffi::OsString;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow};
use clap::Args;

use ld_core::evaluation::face::FaceFrames;
use ld_core::evaluation::{FaceBox, FaceOnset};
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

    /// Starts the sidecar with `argv` and waits for it (within the timeout): its exit code,
    /// stdout and last stderr line. An interpreter that cannot start or has no `ldcore` is a
    /// plain error; a timeout a [`SidecarFault`].
    pub fn wait(&self, argv: &[OsString], interactive: bool) -> anyhow::Result<Finished> {
        let python = &self.python;
        let cleanup = || {
            if let Some(p) = self.cleanup {
                let _ = std::fs::remove_file(p);
            }
        };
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
        cmd.stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let mut child = cmd.spawn().map_err(|e| {
            anyhow!(
                "cannot start the perception sidecar with Python '{}': {e} (set --python or LD_PYTHON, or run `make venv`)",
                python.display()
            )
        })?;
        let mut out_pipe = child.stdout.take().context("sidecar stdout")?;
        let mut err_pipe = child.stderr.take().context("sidecar stderr")?;
        let out_reader = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = out_pipe.read_to_string(&mut s);
            s
        });
        let err_reader = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = err_pipe.read_to_string(&mut s);
            s
        });
        let spinner = crate::progress::spinner(interactive, self.spinner);
        let deadline = Instant::now() + Duration::from_secs_f64(self.timeout_s);
        let status = loop {
            if let Some(status) = child
                .try_wait()
                .context("waiting for the perception sidecar")?
            {
                break status;
            }
            if Instant::now() >= deadline {
                let _ = child.kill();
                let _ = child.wait();
                cleanup();
                return Err(fault(format!(
                    "still running after {} s, killed (raise --perception-timeout-s)",
                    self.timeout_s
                )));
            }
            spinner.tick();
            // Short: the sidecar's end is noticed within 5 ms.
            std::thread::sleep(Duration::from_millis(5));
        };
        spinner.finish_and_clear();
        let stdout = out_reader.join().unwrap_or_default();
        let stderr = err_reader.join().unwrap_or_default();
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
                python.display()
            ));
        }
        Ok(Finished {
            code: status.code(),
            status: status.to_string(),
            stdout,
            message,
        })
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

/// A `.npy` file of the `images` (all of one size) as an `N × H × W × 3` uint8 stack.
fn write_npy(path: &Path, images: &[ld_core::render::RgbImage]) -> anyhow::Result<()> {
    use std::io::Write;
    let (w, h) = images.first().map_or((0, 0), |i| (i.width_px, i.height_px));
    let mut header = format!(
        "{{'descr': '|u1', 'fortran_order': False, 'shape': ({}, {h}, {w}, 3), }}",
        images.len()
    );
    // The magic, version 1.0 and a header padded to a multiple of 64 bytes ending in '\n'.
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    f.write_all(b"\x93NUMPY\x01\x00")?;
    f.write_all(&u16::try_from(header.len())?.to_le_bytes())?;
    f.write_all(header.as_bytes())?;
    for im in images {
        f.write_all(&im.data)?;
    }
    f.flush()?;
    Ok(())
}

impl FaceDetector {
    /// The face onset of `frames`: the sidecar's `face detect` on all of them in one process.
    /// A detector that cannot run here (no model: exit 1; no Python or no `ldcore`) gives
    /// [`FaceOnset::no_detector`] with the reason; a sidecar that misbehaves is an error.
    pub fn onset(&self, frames: &FaceFrames) -> anyhow::Result<FaceOnset> {
        let dir = tempfile::Builder::new().prefix("ld-faces-").tempdir()?;
        let stack = dir.path().join("frames.npy");
        write_npy(&stack, &frames.images)?;
        let mut argv: Vec<OsString> = vec!["face".into(), "detect".into(), stack.into()];
        if let Some(m) = &self.models_dir {
            argv.push("--models-dir".into());
            argv.push(m.into());
        }
        let call = SidecarCall {
            python: interpreter(self.python.as_ref()),
            timeout_s: 600.0,
            spinner: "faces",
            bad_input: "face detector: ",
            cleanup: None,
        };
        let finished = match call.wait(&argv, false) {
            Ok(f) => f,
            Err(e) if e.downcast_ref::<SidecarFault>().is_none() => {
                return Ok(FaceOnset::no_detector(e.to_string()));
            }
            Err(e) => return Err(e),
        };
        if finished.code == Some(1) {
            return Ok(FaceOnset::no_detector(finished.message));
        }
        let stdout = finished.stdout.clone();
        call.summary(finished)?;
        let mut boxes = vec![Vec::new(); frames.images.len()];
        let mut answered = 0;
        for line in stdout.lines().filter(|l| l.contains("\"image\"")) {
            let row: FaceLine = serde_json::from_str(line)
                .map_err(|e| fault(format!("face detect printed {line:?} ({e})")))?;
            let slot = boxes
                .get_mut(row.image)
                .ok_or_else(|| fault(format!("face detect answered for image {}", row.image)))?;
            *slot = row
                .faces
                .iter()
                .map(|v| FaceBox::from_values(v))
                .collect::<Option<Vec<_>>>()
                .ok_or_else(|| fault(format!("face detect printed a bad box in {line:?}")))?;
            answered += 1;
        }
        if answered != frames.images.len() {
            return Err(fault(format!(
                "face detect answered for {answered} of {} images",
                frames.images.len()
            )));
        }
        Ok(frames.onset(&boxes)?)
    }
}

/// One line of `face detect`'s output.
#[derive(Debug, serde::Deserialize)]
struct FaceLine {
    image: usize,
    faces: Vec<Vec<f64>>,
}
