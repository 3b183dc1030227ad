//! Files in and out: TOML inputs, atomic output.

use std::fs;
use std::path::{Path, PathBuf};

use hopper_core::{CoreError, RobotParams, Start, Terrain};
use hopper_host::{folder_of, FileKind, OutputLock};

use crate::error::{CliError, CliResult};

/// Reads a whole text file, the one way every file flag is read: at most
/// [`hopper_core::limits::MAX_INPUT_BYTES`] (a larger file, or an endless stream such as
/// `/dev/zero`, is refused naming its size and the limit) and text only (a NUL byte ends the
/// read at once). Errors name the flag and the path.
pub fn read_text(flag: &str, path: &Path) -> CliResult<String> {
    use std::io::Read;
    let bad = |why: String| CliError::input(format!("{flag} {}: {why}", path.display()));
    let limit = hopper_core::limits::MAX_INPUT_BYTES;
    let too_large = |size: String| bad(format!("{size} is above the limit of {} MiB for an input file", limit >> 20));
    let mut file = fs::File::open(path).map_err(|e| bad(e.to_string()))?;
    if let Ok(meta) = file.metadata() {
        if meta.is_file() && meta.len() > limit {
            return Err(too_large(format!("{} bytes", meta.len())));
        }
    }
    let mut bytes = Vec::new();
    let mut chunk = vec![0u8; 1 << 16];
    loop {
        let n = file.read(&mut chunk).map_err(|e| bad(e.to_string()))?;
        if n == 0 {
            break;
        }
        if let Some(at) = chunk[..n].iter().position(|&b| b == 0) {
            return Err(bad(format!("not a text file (a NUL byte at byte {})", bytes.len() + at)));
        }
        bytes.extend_from_slice(&chunk[..n]);
        if bytes.len() as u64 > limit {
            return Err(too_large(format!("more than {} bytes", limit)));
        }
    }
    String::from_utf8(bytes).map_err(|e| bad(format!("not UTF-8 text ({e})")))
}

/// The robot flags every command takes.
#[derive(clap::Args)]
pub struct RobotFlags {
    /// Robot parameters (TOML; any subset of keys overrides the preset in use: --preset, the
    /// file's own `preset = NAME`, or the default).
    #[arg(long, value_name = "R.toml")]
    robot: Option<PathBuf>,
    /// A named robot preset: paper or calibrated (default: calibrated); --robot overrides it.
    #[arg(long, value_name = "NAME")]
    preset: Option<String>,
}

impl RobotFlags {
    /// Whether `--robot` or `--preset` was given.
    pub fn given(&self) -> bool {
        self.robot.is_some() || self.preset.is_some()
    }

    /// The robot of `--robot FILE` over `--preset NAME`, or the preset alone, or the default.
    pub fn load(&self) -> CliResult<RobotParams> {
        load_robot(self.robot.as_deref(), self.preset.as_deref())
    }
}

/// The robot of `--robot FILE` over `--preset NAME`, or the preset alone, or the default preset.
pub(crate) fn load_robot(file: Option<&Path>, preset: Option<&str>) -> CliResult<RobotParams> {
    match (file, preset) {
        (Some(path), _) => RobotParams::from_toml_over(preset, &read_text("--robot", path)?)
            .map_err(|e| CliError::input(format!("--robot {}: {e}", path.display()))),
        (None, Some(name)) => RobotParams::preset(name).map_err(|e| CliError::input(format!("--preset: {e}"))),
        (None, None) => Ok(RobotParams::preset(hopper_core::params::DEFAULT_PRESET)?),
    }
}

/// A pool of `--jobs N` threads (`None`: one per core), N checked against the limit.
pub fn thread_pool(jobs: Option<usize>) -> CliResult<rayon::ThreadPool> {
    Ok(hopper_host::thread_pool("--jobs", jobs)?)
}

/// Checks `--jobs N` against the limit of [`hopper_core::limits::MAX_JOBS`].
pub fn check_jobs(n: usize) -> CliResult<()> {
    hopper_core::limits::check_jobs("--jobs", n).map_err(CliError::input)
}

/// A core check of the values of `flag`, its error prefixed with the flag.
pub fn flag_check<T>(flag: &str, result: Result<T, CoreError>) -> CliResult<T> {
    result.map_err(|e| CliError::input(format!("{flag}: {e}")))
}

/// The start apex of `--y0 M` and `--xdot M/S`, checked; the error names the flag.
pub fn start(y0: f64, xdot: f64) -> CliResult<Start> {
    let s = Start { y0, xdot0: xdot };
    s.validate().map_err(|e| {
        let flag = match &e {
            CoreError::Invalid { field, .. } if field == "xdot0" => "--xdot",
            _ => "--y0",
        };
        CliError::input(format!("{flag}: {e}"))
    })?;
    Ok(s)
}

/// The terrain of `--terrain FILE`, or flat ground.
pub fn load_terrain(file: Option<&Path>) -> CliResult<Terrain> {
    match file {
        Some(path) => Terrain::from_toml_str(&read_text("--terrain", path)?)
            .map_err(|e| CliError::input(format!("--terrain {}: {e}", path.display()))),
        None => Ok(Terrain::flat()),
    }
}

/// Writes `contents` to `path` atomically ([`hopper_host::write_atomic`]), so a reader never
/// sees half a file.
pub fn write_atomic(path: &Path, contents: &[u8]) -> CliResult<()> {
    hopper_host::write_atomic(path, contents).map_err(|e| match e.kind() {
        std::io::ErrorKind::InvalidInput => CliError::input(format!("--out {}: {e}", path.display())),
        _ => CliError::runtime(format!("writing {}: {e}", path.display())),
    })
}

/// Checks before a long run that `--out` can be written, so the work is not lost at the end:
/// its folder exists, it is not a folder itself, and a file can be created beside it.
pub fn check_out_dir(path: &Path) -> CliResult<()> {
    let bad = |why: String| CliError::input(format!("--out {}: {why}", path.display()));
    let dir = folder_of(path);
    if !dir.is_dir() {
        return Err(bad(format!("folder {} does not exist", dir.display())));
    }
    if path.is_dir() {
        return Err(bad("is a folder; give a file name".into()));
    }
    let name = path.file_name().ok_or_else(|| bad("not a file name".into()))?;
    let probe = dir.join(format!(".{}.probe-{}", name.to_string_lossy(), std::process::id()));
    fs::File::create(&probe).map_err(|e| bad(format!("cannot write in folder {}: {e}", dir.display())))?;
    let _ = fs::remove_file(&probe);
    Ok(())
}

/// Prepares `--out` before any work: checked writable ([`check_out_dir`]), locked against a
/// second writer ([`hopper_host::lock_output`]; the lock goes with the returned guard), and
/// refused when it holds a file of another kind than `writes` unless `force`
/// ([`hopper_host::check_replace`]).
pub fn prepare_out(path: &Path, writes: &[FileKind], force: bool) -> CliResult<OutputLock> {
    check_out_dir(path)?;
    let lock = hopper_host::lock_output(path).map_err(|e| CliError::input(format!("--out {}: {e}", path.display())))?;
    hopper_host::check_replace(path, writes, force)
        .map_err(|e| CliError::input(format!("--out {}: {e}", path.display())))?;
    Ok(lock)
}

/// The adapting controller's settings of `--adapt [adapt.toml]` (`""`: the defaults), checked.
pub fn adapt_settings(file: &str) -> CliResult<hopper_core::policy::AdaptSettings> {
    if file.is_empty() {
        return Ok(hopper_core::policy::AdaptSettings::default());
    }
    let bad = |e: hopper_core::CoreError| CliError::input(format!("--adapt {file}: {e}"));
    let s: hopper_core::policy::AdaptSettings =
        hopper_core::error::parse_toml("adapt", &read_text("--adapt", Path::new(file))?).map_err(bad)?;
    s.validate().map_err(bad)?;
    Ok(s)
}
