//! Bounded reading and atomic writing of files: the one place every reader and every save in
//! the crate goes through. It sits below every other module (it depends on none), so that the
//! format readers, the spectrum tables and the phase tables can all take [`Limits`].

/// Resource bounds that readers enforce before allocating.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Largest file accepted, in bytes.
    pub max_file_bytes: u64,
    /// Most samples (rows) in one spectrum.
    pub max_samples: usize,
    /// Most value columns in one table.
    pub max_columns: usize,
}

impl Default for Limits {
    /// 256 MiB files, 10⁶ samples, 4096 columns.
    fn default() -> Self {
        Limits {
            max_file_bytes: 256 << 20,
            max_samples: 1_000_000,
            max_columns: 4096,
        }
    }
}

impl Limits {
    /// The default limits with 1 GiB files: what `.wvr` assets are read with (a level-4 BRDF
    /// stored losslessly is a few hundred MB).
    #[must_use]
    pub const fn for_assets() -> Limits {
        Limits {
            max_file_bytes: 1 << 30,
            max_samples: 1_000_000,
            max_columns: 4096,
        }
    }
}

/// The bytes of a regular file of at most `limits.max_file_bytes`, refused before reading when
/// larger. A FIFO, a device or a directory is refused before it is opened (opening a FIFO
/// blocks until someone writes to it; a device has no length to check).
///
/// # Errors
/// The open or read error, or `InvalidData` naming the size and the limit, or `InvalidInput`
/// for something that is not a regular file.
pub(crate) fn read_bytes(path: &std::path::Path, limits: &Limits) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (a directory, device or pipe cannot be read as data)",
        ));
    }
    let too_large = |len: u64| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "file is {len} bytes, more than the limit of {} bytes",
                limits.max_file_bytes
            ),
        )
    };
    if meta.len() > limits.max_file_bytes {
        return Err(too_large(meta.len()));
    }
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    // The file may grow between the check and the read: never read past the limit.
    file.take(limits.max_file_bytes + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limits.max_file_bytes {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// The text of a file read with [`read_bytes`]. Bytes that are not UTF-8 are replaced
/// (spectra and IES keyword lines may be Latin-1).
///
/// # Errors
/// As [`read_bytes`].
pub(crate) fn read_text(path: &std::path::Path, limits: &Limits) -> std::io::Result<String> {
    let bytes = read_bytes(path, limits)?;
    Ok(match String::from_utf8(bytes) {
        Ok(s) => s,
        Err(e) => String::from_utf8_lossy(e.as_bytes()).into_owned(),
    })
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, written,
/// fsynced, then renamed over `path` (and the directory fsynced), so an interrupted save
/// never leaves a damaged file where a good one was.
///
/// # Errors
/// Any I/O error; the temporary file is removed on failure.
pub fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_cleans_up() {
        let dir = std::env::temp_dir().join(format!("waverad-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.json");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let leftovers = std::fs::read_dir(&dir).unwrap().count();
        assert_eq!(leftovers, 1);
        // A save into a missing directory fails and leaves nothing behind.
        assert!(write_atomic(&dir.join("missing/b.json"), b"x").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn oversized_files_are_refused_before_reading() {
        let dir = std::env::temp_dir().join(format!("waverad-limit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("big.csv");
        std::fs::write(&p, vec![b'1'; 2048]).unwrap();
        let lim = Limits {
            max_file_bytes: 1024,
            ..Limits::default()
        };
        let e = read_text(&p, &lim).unwrap_err();
        assert!(e.to_string().contains("more than the limit of 1024 bytes"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
