//! Reading an input file (a data file, an MJCF model, a baseline) safely: it must be a regular
//! file (a FIFO would block the run forever, a link to `/dev/zero` would read until memory runs
//! out), readable, and no larger than its kind's limit. Every message says what the file is,
//! never just "not found".

use std::io::Read;
use std::path::Path;

/// Largest data file (`<id>.toml`) read: the largest of the 17 is 63 KB; 1 MiB is 16 times that.
pub const MAX_DATA_BYTES: u64 = 1 << 20;
/// Largest MJCF model read: the largest of the 17 is 4 KB; 1 MiB leaves room for any
/// hand-written model of a course system.
pub const MAX_MJCF_BYTES: u64 = 1 << 20;
/// Largest baseline read: the committed one is 0.26 MB for 716 comparisons (about 360 bytes
/// each); 64 MiB holds 180,000 comparisons.
pub const MAX_BASELINE_BYTES: u64 = 64 << 20;

/// Checks that `path` names a readable regular file of at most `limit` bytes (following links)
/// and reads it. The error is a predicate (`not found`, `is not a regular file (it is a named
/// pipe)`) that the caller puts after what the file is (`MJCF file not found`).
pub fn read(path: &Path, limit: u64) -> Result<Vec<u8>, String> {
    let meta = std::fs::metadata(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => "not found".to_string(),
        std::io::ErrorKind::PermissionDenied => "cannot be read: permission denied".to_string(),
        _ => format!("cannot be read: {e}"),
    })?;
    let ft = meta.file_type();
    if !ft.is_file() {
        return Err(format!("is not a regular file (it is {})", kind(&ft)));
    }
    if meta.len() > limit {
        return Err(format!("is {} bytes, more than the {limit} bytes such a file may have", meta.len()));
    }
    let f = std::fs::File::open(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::PermissionDenied => "cannot be read: permission denied".to_string(),
        _ => format!("cannot be read: {e}"),
    })?;
    // The size is read again through the open file: a file that grew since the check is still
    // cut at the limit, and one over it refused.
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    f.take(limit + 1).read_to_end(&mut bytes).map_err(|e| format!("cannot be read: {e}"))?;
    if bytes.len() as u64 > limit {
        return Err(format!("is more than the {limit} bytes such a file may have"));
    }
    Ok(bytes)
}

/// [`read`], as UTF-8 text.
pub fn read_text(path: &Path, limit: u64) -> Result<String, String> {
    String::from_utf8(read(path, limit)?).map_err(|e| format!("is not UTF-8 text (byte {} is invalid)", e.utf8_error().valid_up_to()))
}

fn kind(ft: &std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if ft.is_dir() {
        "a directory"
    } else if ft.is_fifo() {
        "a named pipe"
    } else if ft.is_char_device() {
        "a character device"
    } else if ft.is_block_device() {
        "a block device"
    } else if ft.is_socket() {
        "a socket"
    } else {
        "not a file"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_what_is_not_a_small_regular_file() {
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("a.toml");
        std::fs::write(&f, "x = 1").unwrap();
        assert_eq!(read_text(&f, 100).unwrap(), "x = 1");
        assert_eq!(read(&f, 4).unwrap_err(), "is 5 bytes, more than the 4 bytes such a file may have");
        assert_eq!(read(&d.path().join("none"), 9).unwrap_err(), "not found");
        assert!(read(d.path(), 9).unwrap_err().contains("a directory"));
        let zero = d.path().join("zero");
        std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
        assert!(read(&zero, 9).unwrap_err().contains("a character device"));
        std::fs::write(&f, [0xff, 0xfe]).unwrap();
        assert!(read_text(&f, 9).unwrap_err().contains("not UTF-8"));
    }
}
