//! Finding and loading the ONNX Runtime shared library (once per process).
//!
//! `ort` is built with `load-dynamic` (STACK.md: the default features download a prebuilt library at
//! build time, which fails offline). The library comes from the PyPI wheel
//! (`pip install onnxruntime==1.31.1` ships `onnxruntime/capi/libonnxruntime.so.1.31.1`). Without a
//! path `ort` dlopens `libonnxruntime.so` and **panics** at first use, so this module finds the file
//! itself, checks that it exists, and only then calls `ort::init_from`.
//!
//! # Search order ([`LibrarySearch::find`])
//!
//! 1. an explicit path passed by the caller ([`LibrarySearch::explicit`]) — authoritative: if it does
//!    not exist that is an error, nothing else is tried;
//! 2. the environment variable `ORT_DYLIB_PATH` (also authoritative when set and non-empty);
//! 3. the project's own Python environment: `<root>/.venv/lib/python3*/site-packages/onnxruntime/capi/
//!    libonnxruntime.so*` for each root in [`LibrarySearch::workspace_roots`] (by default: the
//!    current directory and its ancestors, then the workspace this crate was built in);
//! 4. `python3 -c "import onnxruntime, os; print(os.path.dirname(onnxruntime.__file__))"` (the
//!    interpreter is [`LibrarySearch::python`], default `python3`; killed after 20 s so a broken
//!    interpreter cannot hang us), then `capi/libonnxruntime.so*` below that directory.
//!
//! When none is found the error is [`NetsError::LibraryNotFound`], which lists every place searched
//! and says exactly what to install ([`crate::INSTALL_HINT`]).
//!
//! # Once per process
//!
//! [`runtime`] initialises ONNX Runtime at most once (a mutex-guarded `OnceLock`) and returns the same
//! [`Runtime`] afterwards, whatever options later callers pass (the first library wins; which one is
//! recorded in [`Runtime::library`]). A failed initialisation is not cached, so a caller may fix the
//! environment and retry.
use crate::error::{NetsError, INSTALL_HINT};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

/// Where a library path came from (the search step that found it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LibrarySource {
    /// Passed by the caller.
    Explicit,
    /// The `ORT_DYLIB_PATH` environment variable.
    EnvVar,
    /// `<root>/.venv/...` of the project.
    ProjectVenv,
    /// The `onnxruntime` package of the `python3` on `PATH` (or the configured interpreter).
    Python,
}

impl LibrarySource {
    /// Human-readable name (error messages, logs).
    pub const fn name(self) -> &'static str {
        match self {
            LibrarySource::Explicit => "the explicit library option",
            LibrarySource::EnvVar => "ORT_DYLIB_PATH",
            LibrarySource::ProjectVenv => "the project's .venv",
            LibrarySource::Python => "python3's onnxruntime package",
        }
    }
}

/// A library file that exists, and the step that found it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FoundLibrary {
    pub path: PathBuf,
    pub source: LibrarySource,
}

/// The inputs of the search, so that tests can run it without touching the process environment.
#[derive(Clone, Debug, Default)]
pub struct LibrarySearch {
    /// Step 1: a path passed by the caller.
    pub explicit: Option<PathBuf>,
    /// Step 2: the value of `ORT_DYLIB_PATH` (read by [`LibrarySearch::from_env`]).
    pub env_var: Option<OsString>,
    /// Step 3: directories whose `.venv` is searched, in order.
    pub workspace_roots: Vec<PathBuf>,
    /// Step 4: the Python interpreter to ask; `None` skips the step.
    pub python: Option<OsString>,
}

impl LibrarySearch {
    /// The default search: `ORT_DYLIB_PATH` from the environment, the current directory and its
    /// ancestors, then the workspace this crate was compiled in (`CARGO_MANIFEST_DIR/../..`), and
    /// `python3`.
    pub fn from_env(explicit: Option<PathBuf>) -> Self {
        let mut roots = Vec::new();
        if let Ok(cwd) = std::env::current_dir() {
            roots.extend(cwd.ancestors().map(Path::to_path_buf));
        }
        let built_in = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        if let Ok(p) = built_in.canonicalize() {
            if !roots.contains(&p) {
                roots.push(p);
            }
        }
        LibrarySearch {
            explicit,
            env_var: std::env::var_os("ORT_DYLIB_PATH").filter(|v| !v.is_empty()),
            workspace_roots: roots,
            python: Some(OsString::from("python3")),
        }
    }

    /// Runs the search (see the module docs for the order). Never panics; never waits more than
    /// about 20 s (the Python probe's limit).
    pub fn find(&self) -> Result<FoundLibrary, NetsError> {
        if let Some(p) = &self.explicit {
            return existing(p, LibrarySource::Explicit);
        }
        if let Some(v) = &self.env_var {
            return existing(Path::new(v), LibrarySource::EnvVar);
        }
        let mut searched = vec![
            "explicit option (none)".to_string(),
            "ORT_DYLIB_PATH (unset)".to_string(),
        ];
        let mut venvs = 0;
        for root in &self.workspace_roots {
            let venv = root.join(".venv");
            if let Some(p) = venv_library(&venv) {
                return Ok(FoundLibrary {
                    path: p,
                    source: LibrarySource::ProjectVenv,
                });
            }
            if venv.is_dir() {
                venvs += 1;
                searched.push(format!(
                    "{}/lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so* (no match)",
                    venv.display()
                ));
            }
        }
        if venvs == 0 {
            searched.push(format!(
                "<workspace>/.venv (none in the {} directories searched)",
                self.workspace_roots.len()
            ));
        }
        match &self.python {
            Some(py) => match python_package_dir(py) {
                Ok(dir) => {
                    if let Some(p) = library_in(&dir.join("capi")) {
                        return Ok(FoundLibrary {
                            path: p,
                            source: LibrarySource::Python,
                        });
                    }
                    searched.push(format!(
                        "{}/capi/libonnxruntime.so* (no match)",
                        dir.display()
                    ));
                }
                Err(why) => searched.push(format!(
                    "`{} -c \"import onnxruntime\"` ({why})",
                    Path::new(py).display()
                )),
            },
            None => searched.push("python3 (skipped)".to_string()),
        }
        Err(NetsError::LibraryNotFound {
            searched: searched.join("; "),
            hint: INSTALL_HINT,
        })
    }
}

fn existing(p: &Path, source: LibrarySource) -> Result<FoundLibrary, NetsError> {
    if p.is_file() {
        Ok(FoundLibrary {
            path: p.to_path_buf(),
            source,
        })
    } else {
        Err(NetsError::LibraryMissing {
            path: p.to_path_buf(),
            source_name: source.name(),
            hint: INSTALL_HINT,
        })
    }
}

/// `libonnxruntime.so*` in `dir`: the plain name first, then the longest versioned one
/// (`libonnxruntime.so.1.31.1` before `.so.1`), sorted for determinism.
fn library_in(dir: &Path) -> Option<PathBuf> {
    let plain = dir.join("libonnxruntime.so");
    if plain.is_file() {
        return Some(plain);
    }
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            p.is_file()
                && p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("libonnxruntime.so."))
        })
        .collect();
    found.sort_by_key(|p| std::cmp::Reverse(p.as_os_str().len()));
    found.into_iter().next()
}

fn venv_library(venv: &Path) -> Option<PathBuf> {
    let lib = venv.join("lib");
    let mut pythons: Vec<PathBuf> = std::fs::read_dir(&lib)
        .ok()?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("python3"))
        })
        .collect();
    pythons.sort();
    pythons
        .iter()
        .find_map(|p| library_in(&p.join("site-packages/onnxruntime/capi")))
}

/// Asks the interpreter where its `onnxruntime` package is; kills it after 20 s.
fn python_package_dir(py: &OsString) -> Result<PathBuf, String> {
    let mut child = Command::new(py)
        .args([
            "-c",
            "import onnxruntime, os; print(os.path.dirname(onnxruntime.__file__))",
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| format!("could not run it: {e}"))?;
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        match child.try_wait() {
            Ok(Some(_)) => break,
            Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(20)),
            Ok(None) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err("timed out after 20 s".to_string());
            }
            Err(e) => return Err(e.to_string()),
        }
    }
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    if !out.status.success() {
        return Err("onnxruntime is not installed for it".to_string());
    }
    let text = String::from_utf8_lossy(&out.stdout).trim().to_string();
    if text.is_empty() {
        return Err("it printed nothing".to_string());
    }
    Ok(PathBuf::from(text))
}

/// An initialised ONNX Runtime: the environment every session is built from.
#[derive(Debug)]
pub struct Runtime {
    pub(crate) env: ort::environment::Environment,
    library: FoundLibrary,
}

impl Runtime {
    /// The library this process loaded.
    pub fn library(&self) -> &FoundLibrary {
        &self.library
    }
}

static RUNTIME: OnceLock<Runtime> = OnceLock::new();
static INIT: Mutex<()> = Mutex::new(());

/// Initialises ONNX Runtime once per process (see the module docs) with the default search and an
/// optional explicit library path, and returns it.
pub fn runtime(explicit: Option<&Path>) -> Result<&'static Runtime, NetsError> {
    if let Some(rt) = RUNTIME.get() {
        return Ok(rt);
    }
    runtime_with(&LibrarySearch::from_env(explicit.map(Path::to_path_buf)))
}

/// [`runtime`] with a caller-built search.
pub fn runtime_with(search: &LibrarySearch) -> Result<&'static Runtime, NetsError> {
    // A poisoned lock only means another thread panicked while holding it; the OnceLock is still
    // consistent, so carry on.
    let _guard = INIT.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(rt) = RUNTIME.get() {
        return Ok(rt);
    }
    let library = search.find()?;
    let load_err = |message: String| NetsError::LibraryLoad {
        path: library.path.clone(),
        message,
    };
    let env = ort::init_from(&library.path)
        .map_err(|e| load_err(e.to_string()))?
        .with_name("simucap")
        .build()
        .map_err(|e| load_err(e.to_string()))?;
    Ok(RUNTIME.get_or_init(|| Runtime { env, library }))
}
