//! Reading the input files a scenario or a command names (scenarios, DBC files, traces,
//! calibrations, comparisons, baselines, suite results): only regular files, and only up to a
//! size limit, so that `bus.dbc = "/dev/zero"` is refused rather than read until memory runs out
//! and a FIFO is refused rather than waited on forever.
//!
//! ```
//! use hilbench_core::files::read_text;
//! let dir = std::env::temp_dir();
//! let err = read_text(&dir).expect_err("a directory is not a regular file");
//! assert!(err.to_string().contains("not a regular file"));
//! ```

use std::io::Read;
use std::path::Path;

/// The largest input file read: 256 MiB. The largest shipped input is a few hundred kB; a
/// recorded trace of a day at 1 kHz as CSV is about 2 GB and is better decimated first.
pub const MAX_INPUT_BYTES: u64 = 256 << 20;

/// Reads the regular file at `path` as UTF-8 text, refusing anything else (a directory, a FIFO,
/// a device such as `/dev/zero`, a socket) and any file over [`MAX_INPUT_BYTES`].
///
/// The error is an [`std::io::Error`] whose text says why (`not a regular file (a FIFO)`,
/// `300000000 bytes: larger than the 256 MiB an input file may have`); callers add the file's name and
/// what it was for. The type is checked before the file is opened, since opening a FIFO blocks
/// until a writer appears; the size is checked on the open file and the read is bounded too, so
/// a file that grows while it is read cannot exceed the limit.
pub fn read_text(path: &Path) -> std::io::Result<String> {
    read_text_limited(path, MAX_INPUT_BYTES)
}

/// [`read_text`] with another limit.
pub fn read_text_limited(path: &Path, limit: u64) -> std::io::Result<String> {
    let bytes = read_limited(path, limit)?;
    String::from_utf8(bytes)
        .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8 text"))
}

/// The bytes of the regular file at `path`, at most `limit` of them; see [`read_text`].
pub fn read_limited(path: &Path, limit: u64) -> std::io::Result<Vec<u8>> {
    check_regular(&std::fs::metadata(path)?)?;
    let file = std::fs::File::open(path)?;
    let meta = file.metadata()?;
    // Again on the open file: the path may have been replaced in between.
    check_regular(&meta)?;
    if meta.len() > limit {
        return Err(too_large(&format!("{} bytes", meta.len()), limit));
    }
    let mut bytes = Vec::new();
    // One byte past the limit tells a file that grew from one that fits.
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large("grew while read", limit));
    }
    Ok(bytes)
}

fn check_regular(meta: &std::fs::Metadata) -> std::io::Result<()> {
    if meta.is_file() {
        return Ok(());
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        format!("not a regular file ({})", kind(meta)),
    ))
}

fn too_large(what: &str, limit: u64) -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        format!(
            "{what}: larger than the {} an input file may have",
            size_text(limit)
        ),
    )
}

/// `256 MiB`, or bytes below 1 MiB.
fn size_text(bytes: u64) -> String {
    if bytes >= 1 << 20 {
        format!("{} MiB", bytes >> 20)
    } else {
        format!("{bytes} bytes")
    }
}

/// What a non-regular file is, for the message.
fn kind(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "neither a file nor a directory"
}

/// The one way hilbench reads a CSV input (traces, comparison tables, thesis tables): the `csv`
/// crate, so quoted fields (`"a, b"`) are one field; lines starting with `#` are comments; cells
/// are trimmed; rows may differ in length (each reader checks what it needs); no header is
/// assumed (each reader decides what its first row is).
pub fn csv_reader(text: &str) -> csv::Reader<&[u8]> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(text.as_bytes())
}

/// A CSV reader's error, naming the line where it has one. (With text already UTF-8 and rows
/// of any length allowed, the reader has hardly anything left to refuse.)
pub fn csv_error(e: &csv::Error) -> String {
    match e.position() {
        Some(p) => format!("line {}: {e}", p.line()),
        None => e.to_string(),
    }
}

/// How many decimals a number is printed with in `text` (`"0.07"` → 2, `"12"` → 0, `"-1.50"`
/// → 2): a published figure is known to that precision and no better. `None` for a number in
/// exponent form (`"1.5e-3"`), whose last digit's place is not its text's, and for text that is
/// not a plain decimal.
pub fn decimals(text: &str) -> Option<u32> {
    let t = text.trim();
    let t = t.strip_prefix(['-', '+']).unwrap_or(t);
    let (int, frac) = t.split_once('.').unwrap_or((t, ""));
    let digits = |s: &str| s.bytes().all(|b| b.is_ascii_digit());
    if int.is_empty() && frac.is_empty() || !digits(int) || !digits(frac) {
        return None;
    }
    u32::try_from(frac.len()).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimals_are_counted_from_the_text() {
        assert_eq!(decimals("0.07"), Some(2));
        assert_eq!(decimals(" -1.50 "), Some(2));
        assert_eq!(decimals("12"), Some(0));
        assert_eq!(decimals("+3."), Some(0));
        assert_eq!(decimals(".5"), Some(1));
        assert_eq!(decimals("1.5e-3"), None);
        assert_eq!(decimals("1,5"), None);
        assert_eq!(decimals(""), None);
        assert_eq!(decimals("-"), None);
        assert_eq!(decimals("0x10"), None);
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir =
            std::env::temp_dir().join(format!("hilbench-core-files-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        dir
    }

    #[test]
    fn reads_a_regular_file() {
        let dir = scratch("ok");
        let p = dir.join("a.txt");
        std::fs::write(&p, "hello").expect("write");
        assert_eq!(read_text(&p).expect("reads"), "hello");
    }

    #[test]
    fn refuses_a_file_over_the_limit() {
        let dir = scratch("big");
        let p = dir.join("a.txt");
        std::fs::write(&p, "0123456789").expect("write");
        assert_eq!(
            read_text_limited(&p, 10).expect("at the limit"),
            "0123456789"
        );
        let e = read_text_limited(&p, 9).expect_err("over the limit");
        assert!(e.to_string().contains("larger than"), "{e}");
    }

    #[test]
    fn refuses_a_directory_and_a_missing_file() {
        let dir = scratch("dir");
        let e = read_text(&dir).expect_err("a directory");
        assert!(
            e.to_string().contains("not a regular file (a directory)"),
            "{e}"
        );
        let e = read_text(&dir.join("missing")).expect_err("missing");
        assert_eq!(e.kind(), std::io::ErrorKind::NotFound);
    }

    #[cfg(unix)]
    #[test]
    fn refuses_a_device_without_reading_it() {
        // /dev/zero never ends: reading it would run out of memory.
        let e = read_text(Path::new("/dev/zero")).expect_err("a device");
        assert!(
            e.to_string()
                .contains("not a regular file (a character device)"),
            "{e}"
        );
    }

    #[test]
    fn refuses_non_utf8() {
        let dir = scratch("utf8");
        let p = dir.join("a.bin");
        std::fs::write(&p, [0xff, 0xfe]).expect("write");
        assert!(read_text(&p).is_err());
    }
}
