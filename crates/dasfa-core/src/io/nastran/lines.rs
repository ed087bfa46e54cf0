//! Streaming line reader over bytes (bounded memory), with byte progress.

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};

/// Progress callback: `(bytes done, bytes total)`.
pub type Progress<'a> = &'a mut dyn FnMut(u64, u64);

/// Reads a file line by line out of one large reused buffer: lines are
/// found with `memchr` and handed out as slices of that buffer (no copy, no
/// allocation per line). Memory is bounded by the buffer (1 MiB, grown only
/// for a longer line).
pub struct Lines<'p> {
    f: std::fs::File,
    buf: Vec<u8>,
    /// Start of the unread part of `buf`.
    start: usize,
    /// End of the valid bytes in `buf`.
    end: usize,
    eof: bool,
    /// 1-based number of the current line.
    pub line_no: usize,
    done: u64,
    total: u64,
    last_report: u64,
    progress: Option<Progress<'p>>,
    path: std::path::PathBuf,
}

const CHUNK: usize = 1 << 20;

impl<'p> Lines<'p> {
    /// Open `path`.
    pub fn open(path: &Path, progress: Option<Progress<'p>>) -> Result<Self> {
        let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let total = f.metadata().map(|m| m.len()).unwrap_or(0);
        Ok(Lines {
            f,
            buf: vec![0; CHUNK],
            start: 0,
            end: 0,
            eof: false,
            line_no: 0,
            done: 0,
            total,
            last_report: 0,
            progress,
            path: path.to_path_buf(),
        })
    }

    /// Move the unread tail to the front and read more; grows the buffer
    /// when a single line fills it.
    fn refill(&mut self) -> Result<()> {
        if self.start > 0 {
            self.buf.copy_within(self.start..self.end, 0);
            self.end -= self.start;
            self.start = 0;
        }
        if self.end == self.buf.len() {
            let n = self.buf.len();
            self.buf.resize(2 * n, 0);
        }
        loop {
            match self.f.read(&mut self.buf[self.end..]) {
                Ok(0) => {
                    self.eof = true;
                    return Ok(());
                }
                Ok(k) => {
                    self.end += k;
                    return Ok(());
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(Error::io(&self.path, e)),
            }
        }
    }

    /// The next line without its end (CR/LF), or `None` at the end of the file.
    pub fn next_line(&mut self) -> Result<Option<(usize, &[u8])>> {
        let (a, b, next) = loop {
            if let Some(k) = memchr::memchr(b'\n', &self.buf[self.start..self.end]) {
                let a = self.start;
                break (a, a + k, a + k + 1);
            }
            if self.eof {
                if self.start == self.end {
                    if let Some(p) = self.progress.as_mut() {
                        p(self.total, self.total);
                    }
                    return Ok(None);
                }
                // last line without a newline
                break (self.start, self.end, self.end);
            }
            self.refill()?;
        };
        self.line_no += 1;
        self.done += (next - a) as u64;
        self.start = next;
        if self.done - self.last_report > (8 << 20) {
            self.last_report = self.done;
            if let Some(p) = self.progress.as_mut() {
                p(self.done, self.total);
            }
        }
        let mut e = b;
        while e > a && matches!(self.buf[e - 1], b'\n' | b'\r') {
            e -= 1;
        }
        Ok(Some((self.line_no, &self.buf[a..e])))
    }
}

/// Read exactly `n` bytes (for small headers).
pub fn read_exact_or_eof<R: Read>(r: &mut R, buf: &mut [u8]) -> std::io::Result<bool> {
    let mut got = 0;
    while got < buf.len() {
        let k = r.read(&mut buf[got..])?;
        if k == 0 {
            return if got == 0 {
                Ok(false)
            } else {
                Err(std::io::ErrorKind::UnexpectedEof.into())
            };
        }
        got += k;
    }
    Ok(true)
}

/// Position of `needle` in `hay`.
pub fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    if needle.is_empty() {
        return None;
    }
    // Short needles on short lines: candidates by their first byte.
    let (first, rest) = (needle[0], &needle[1..]);
    memchr::memchr_iter(first, hay).find(|&i| hay[i + 1..].starts_with(rest))
}
