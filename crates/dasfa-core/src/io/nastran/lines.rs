//! Streaming line reader over bytes (bounded memory), with byte progress.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use crate::error::{Error, Result};

/// Progress callback: `(bytes done, bytes total)`.
pub type Progress<'a> = &'a mut dyn FnMut(u64, u64);

/// Reads a file line by line into a reused buffer.
pub struct Lines<'p> {
    r: BufReader<std::fs::File>,
    buf: Vec<u8>,
    /// 1-based number of the current line.
    pub line_no: usize,
    done: u64,
    total: u64,
    last_report: u64,
    progress: Option<Progress<'p>>,
    path: std::path::PathBuf,
}

impl<'p> Lines<'p> {
    /// Open `path`.
    pub fn open(path: &Path, progress: Option<Progress<'p>>) -> Result<Self> {
        let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let total = f.metadata().map(|m| m.len()).unwrap_or(0);
        Ok(Lines {
            r: BufReader::with_capacity(1 << 20, f),
            buf: Vec::with_capacity(256),
            line_no: 0,
            done: 0,
            total,
            last_report: 0,
            progress,
            path: path.to_path_buf(),
        })
    }

    /// The next line without its end (CR/LF), or `None` at the end of the file.
    pub fn next_line(&mut self) -> Result<Option<(usize, &[u8])>> {
        self.buf.clear();
        let n = self
            .r
            .read_until(b'\n', &mut self.buf)
            .map_err(|e| Error::io(&self.path, e))?;
        if n == 0 {
            if let Some(p) = self.progress.as_mut() {
                p(self.total, self.total);
            }
            return Ok(None);
        }
        self.line_no += 1;
        self.done += n as u64;
        if self.done - self.last_report > (8 << 20) {
            self.last_report = self.done;
            if let Some(p) = self.progress.as_mut() {
                p(self.done, self.total);
            }
        }
        let mut end = self.buf.len();
        while end > 0 && matches!(self.buf[end - 1], b'\n' | b'\r') {
            end -= 1;
        }
        Ok(Some((self.line_no, &self.buf[..end])))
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
    if needle.is_empty() || hay.len() < needle.len() {
        return None;
    }
    let first = needle[0];
    let last = hay.len() - needle.len();
    let mut i = 0;
    while i <= last {
        match hay[i..=last].iter().position(|&c| c == first) {
            Some(k) => {
                i += k;
                if &hay[i..i + needle.len()] == needle {
                    return Some(i);
                }
                i += 1;
            }
            None => return None,
        }
    }
    None
}
