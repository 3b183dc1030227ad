//! Output files: written atomically (a reader sees the old file or the new one, never half),
//! locked while a writer holds them, and never written over a file of another kind.

use std::fmt;
use std::fs;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

/// What a file holds, as far as replacing it goes: a writer replaces a file only of a kind it
/// writes ([`check_replace`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FileKind {
    /// A hopper JSON document with this schema tag (`hopper.sim/2`, …).
    Document(String),
    /// A trajectory CSV (`hopper simulate --out FILE.csv`).
    TrajectoryCsv,
    /// A terrain TOML file (`hopper terrain random`).
    Terrain,
    /// Anything else (JSON of no hopper schema, another text, a binary, not a regular file),
    /// described.
    Other(String),
}

impl FileKind {
    /// A hopper document of schema `tag`.
    pub fn document(tag: &str) -> Self {
        FileKind::Document(tag.to_string())
    }

    /// The kind as its current revision: a document of an older tag hopper still reads as
    /// the current tag of its kind (`hopper.return_map/1` as `hopper.return-map/2`,
    /// [`hopper_core::report::current_schema`]); any other kind as it is.
    pub fn current(&self) -> Self {
        match self {
            FileKind::Document(tag) => FileKind::document(hopper_core::report::current_schema(tag)),
            other => other.clone(),
        }
    }
}

impl fmt::Display for FileKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FileKind::Document(tag) => write!(f, "a {tag} document"),
            FileKind::TrajectoryCsv => write!(f, "a trajectory CSV"),
            FileKind::Terrain => write!(f, "a terrain TOML file"),
            FileKind::Other(what) => write!(f, "{what}"),
        }
    }
}

/// Bytes read to tell a file's kind before the whole of a JSON file is scanned for its tag.
const SNIFF_BYTES: usize = 64 * 1024;

/// Largest file read whole to see whether it is a terrain TOML, bytes.
const MAX_TERRAIN_BYTES: u64 = 1 << 20;

/// The top-level `schema` of a JSON document; every other key is skipped unread.
#[derive(serde::Deserialize)]
struct Tagged {
    schema: Option<serde_json::Value>,
}

/// The kind of the file at `path` ([`FileKind`]), or `None` when there is none or it is empty
/// (nothing to lose). A JSON file is scanned to its end for its top-level `schema`, without
/// holding it in memory.
pub fn kind_of(path: &Path) -> io::Result<Option<FileKind>> {
    let meta = match fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e),
    };
    if !meta.is_file() {
        return Ok(Some(FileKind::Other("not a regular file".into())));
    }
    if meta.len() == 0 {
        return Ok(None);
    }
    let mut file = fs::File::open(path)?;
    let mut head = Vec::with_capacity(SNIFF_BYTES);
    (&mut file).take(SNIFF_BYTES as u64).read_to_end(&mut head)?;
    let text = String::from_utf8_lossy(&head);
    if text.trim_start().starts_with('{') {
        let reader = io::BufReader::new(io::Cursor::new(head).chain(file));
        let tag = match serde_json::from_reader::<_, Tagged>(reader) {
            Ok(Tagged { schema: Some(serde_json::Value::String(tag)) }) => tag,
            Ok(_) => return Ok(Some(FileKind::Other("a JSON file without a schema tag".into()))),
            Err(_) => return Ok(Some(FileKind::Other("a file that is not whole JSON".into()))),
        };
        return Ok(Some(if tag.starts_with("hopper.") {
            FileKind::Document(tag)
        } else {
            FileKind::Other(format!("a {tag:?} document (not hopper's)"))
        }));
    }
    if text.lines().next() == Some(hopper_core::report::TRAJECTORY_CSV_HEADER) {
        return Ok(Some(FileKind::TrajectoryCsv));
    }
    if meta.len() <= MAX_TERRAIN_BYTES {
        let whole = fs::read(path)?;
        if let Ok(toml) = std::str::from_utf8(&whole) {
            if hopper_core::Terrain::from_toml_str(toml).is_ok() {
                return Ok(Some(FileKind::Terrain));
            }
        }
    }
    Ok(Some(FileKind::Other("a file hopper did not write".into())))
}

/// Checks that `path` may be replaced by a writer of the kinds `writes`: it may when there is
/// no file (or an empty one), when it holds one of those kinds (an older revision of a
/// document kind counts as that kind, [`FileKind::current`]), or with `force`. The error
/// names what the file holds and what the writer writes; a file that cannot be read to tell its
/// kind is refused too.
pub fn check_replace(path: &Path, writes: &[FileKind], force: bool) -> Result<(), String> {
    if force {
        return Ok(());
    }
    let wrote = writes.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(" or ");
    match kind_of(path) {
        Ok(None) => Ok(()),
        Ok(Some(kind)) if writes.contains(&kind) || writes.contains(&kind.current()) => Ok(()),
        Ok(Some(kind)) => {
            Err(format!("holds {kind}, and this command writes {wrote}: give another file, or --force to replace it"))
        }
        Err(e) => {
            Err(format!("cannot be read to see what it holds ({e}): give another file, or --force to replace it"))
        }
    }
}

/// An exclusive lock on an output file, held until dropped, when its lock file is removed: a
/// second writer of the same file (a CLI command, `Campaign.save`) is refused rather than both
/// writing and one result lost.
#[derive(Debug)]
pub struct OutputLock {
    file: fs::File,
    path: PathBuf,
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        // Removed while still locked, so no writer that opens the path afterwards takes it.
        let _ = fs::remove_file(&self.path);
        let _ = fs4::FileExt::unlock(&self.file);
    }
}

/// Why [`lock_output`] could not lock a file.
#[derive(Debug)]
pub enum LockError {
    /// Another writer holds the lock (the lock file's path).
    Held(PathBuf),
    /// The lock file could not be made or locked.
    Io(PathBuf, io::Error),
}

impl fmt::Display for LockError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LockError::Held(lock) => write!(
                f,
                "another hopper is writing it (it holds {}); wait for it or give another file",
                lock.display()
            ),
            LockError::Io(lock, e) => write!(f, "cannot lock it with {}: {e}", lock.display()),
        }
    }
}

/// The lock file of output `path`: `.NAME.lock` beside it (the output itself is replaced by
/// every atomic write, so it cannot carry the lock).
pub fn lock_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    folder_of(path).join(format!(".{name}.lock"))
}

/// Locks output `path` for this writer ([`OutputLock`]); the lock file is removed when the lock
/// is dropped, so it does not outlive the writer.
pub fn lock_output(path: &Path) -> Result<OutputLock, LockError> {
    let lock = lock_path(path);
    // A writer that opened the lock file just before its holder removed it would lock a file
    // no longer at the path: it opens again then.
    for _ in 0..8 {
        let file = fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock)
            .map_err(|e| LockError::Io(lock.clone(), e))?;
        match fs4::FileExt::try_lock(&file) {
            Ok(()) => {}
            Err(fs4::TryLockError::WouldBlock) => return Err(LockError::Held(lock)),
            Err(fs4::TryLockError::Error(e)) => return Err(LockError::Io(lock, e)),
        }
        if still_at(&file, &lock) {
            return Ok(OutputLock { file, path: lock });
        }
    }
    Err(LockError::Held(lock))
}

/// Whether the open `file` is still the one at `path`.
#[cfg(unix)]
fn still_at(file: &fs::File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// Whether the open `file` is still the one at `path` (assumed where inodes cannot be
/// compared).
#[cfg(not(unix))]
fn still_at(_file: &fs::File, path: &Path) -> bool {
    path.exists()
}

/// Writes `contents` to `path` atomically: a temporary file beside it, flushed to disk, then
/// renamed over the target. A path without a file name is `ErrorKind::InvalidInput`; on any
/// failure the temporary file is removed.
pub fn write_atomic(path: &Path, contents: &[u8]) -> io::Result<()> {
    let Some(name) = path.file_name() else {
        return Err(io::Error::new(io::ErrorKind::InvalidInput, "not a file name"));
    };
    let tmp = folder_of(path).join(format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id()));
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// The folder `path` is written in (`.` for a bare file name).
pub fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_write_replaces_the_file_and_leaves_no_temporary_behind() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.json");
        fs::write(&path, "old").unwrap();
        write_atomic(&path, b"new\n").unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "new\n");
        let names: Vec<_> = fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("out.json")]);
    }

    #[test]
    fn a_failed_write_keeps_the_old_file_and_names_no_file_as_invalid_input() {
        let dir = tempfile::tempdir().unwrap();
        // A folder in the target's place: the rename fails, the temporary file is removed.
        let target = dir.path().join("taken");
        fs::create_dir(&target).unwrap();
        fs::write(target.join("inside"), "kept").unwrap();
        assert!(write_atomic(&target, b"x").is_err());
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1, "only the folder is left");
        let missing = dir.path().join("no-such-folder").join("f.json");
        assert_eq!(write_atomic(&missing, b"x").unwrap_err().kind(), io::ErrorKind::NotFound);
        assert_eq!(write_atomic(Path::new("/"), b"x").unwrap_err().kind(), io::ErrorKind::InvalidInput);
    }

    #[test]
    fn a_file_is_replaced_only_by_a_writer_of_its_kind() {
        let dir = tempfile::tempdir().unwrap();
        let at = |name: &str, text: &str| {
            let p = dir.path().join(name);
            fs::write(&p, text).unwrap();
            p
        };
        let sim = FileKind::document("hopper.sim/1");
        // The schema is found after a long array too (sorted keys put it late).
        let late = format!("{{\"cycles\":[{}0],\"schema\":\"hopper.sim/1\"}}", "1,".repeat(40_000));
        assert_eq!(kind_of(&at("late.json", &late)).unwrap(), Some(sim.clone()));
        assert_eq!(kind_of(&at("t.toml", "name = \"x\"\n")).unwrap(), Some(FileKind::Terrain));
        assert_eq!(kind_of(&at("empty.json", "")).unwrap(), None);
        assert_eq!(kind_of(&dir.path().join("none.json")).unwrap(), None);
        assert!(matches!(kind_of(&at("learn.toml", "alpha = 0.3\n")).unwrap(), Some(FileKind::Other(_))));
        assert!(matches!(kind_of(&at("x.json", "{\"schema\": \"other/1\"}")).unwrap(), Some(FileKind::Other(_))));
        assert!(check_replace(&dir.path().join("late.json"), std::slice::from_ref(&sim), false).is_ok());
        let e = check_replace(&dir.path().join("learn.toml"), std::slice::from_ref(&sim), false).unwrap_err();
        assert!(e.contains("hopper did not write") && e.contains("hopper.sim/1") && e.contains("--force"), "{e}");
        assert!(check_replace(&dir.path().join("learn.toml"), &[sim], true).is_ok());
    }

    #[test]
    fn a_lock_refuses_a_second_writer_and_goes_with_its_holder() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("r.json");
        let lock = lock_output(&out).unwrap();
        assert!(lock_path(&out).exists());
        assert!(matches!(lock_output(&out), Err(LockError::Held(_))));
        drop(lock);
        assert!(!lock_path(&out).exists(), "the lock file outlived its writer");
        drop(lock_output(&out).unwrap());
    }

    #[test]
    fn a_bare_name_is_written_in_the_current_folder() {
        assert_eq!(folder_of(Path::new("r.json")), PathBuf::from("."));
        assert_eq!(folder_of(Path::new("a/r.json")), PathBuf::from("a"));
    }
}
