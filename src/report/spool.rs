//! Spools: output that grows with the number of seeds (a row per episode of every seed), kept
//! in an anonymous temporary file while the run goes on instead of in memory.
//!
//! A spooled table's file holds exactly the text of its final CSV (header and rows, written by
//! the same CSV writer as an in-memory table), so [`super::write`] copies it into the staging
//! directory unchanged and the results directory is still written whole or not at all. The
//! file has no name (`tempfile::tempfile`, created in the system temporary directory): it
//! disappears when the last handle is dropped, and a killed run leaves nothing behind.

use crate::{Error, Result};
use std::fs::File;
use std::io::Read;
use std::path::PathBuf;
use std::sync::Mutex;

/// Where spools are created, for messages: the system temporary directory (`TMPDIR`).
fn spool_dir() -> PathBuf {
    std::env::temp_dir()
}

/// An anonymous temporary file that is appended to and read back from any position, by any
/// number of readers at once (each with its own offset).
#[derive(Debug)]
pub struct SpoolFile {
    file: File,
}

impl SpoolFile {
    /// A new, empty spool file.
    pub fn new() -> Result<SpoolFile> {
        let file = tempfile::tempfile().map_err(|e| Error::io(spool_dir(), e))?;
        Ok(SpoolFile { file })
    }

    /// A handle that appends at the end of the file (writes through it are not buffered).
    pub fn appender(&self) -> Result<File> {
        self.file.try_clone().map_err(|e| Error::io(spool_dir(), e))
    }

    /// A reader from the start of the file, independent of the writer and other readers.
    pub fn reader(&self) -> SpoolReader<'_> {
        SpoolReader {
            file: &self.file,
            pos: 0,
        }
    }
}

/// Reads a [`SpoolFile`] from its start with positional reads (the file's shared offset, which
/// the appender uses, is never moved).
#[derive(Debug)]
pub struct SpoolReader<'a> {
    file: &'a File,
    pos: u64,
}

impl Read for SpoolReader<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        #[cfg(unix)]
        let n = std::os::unix::fs::FileExt::read_at(self.file, buf, self.pos)?;
        #[cfg(windows)]
        let n = std::os::windows::fs::FileExt::seek_read(self.file, buf, self.pos)?;
        self.pos += n as u64;
        Ok(n)
    }
}

/// The rows of one table, appended as CSV text to a [`SpoolFile`] as they arrive.
///
/// The first write error is kept and returned by every later read, so a table whose spool
/// failed can never be written or derived from as if complete.
#[derive(Debug)]
pub struct CsvSpool {
    file: SpoolFile,
    state: Mutex<Writing>,
}

#[derive(Debug)]
struct Writing {
    writer: csv::Writer<File>,
    rows: usize,
    /// The length of the header line in bytes, where the rows start.
    header: u64,
    failed: Option<String>,
}

impl CsvSpool {
    /// A spool whose file starts with the header `columns`.
    pub fn new(columns: &[String]) -> Result<CsvSpool> {
        let file = SpoolFile::new()?;
        let mut writer = csv::Writer::from_writer(file.appender()?);
        writer
            .write_record(columns)
            .map_err(|e| Error::format("a spooled table's header", e))?;
        writer.flush().map_err(|e| Error::io(spool_dir(), e))?;
        let header = file
            .file
            .metadata()
            .map_err(|e| Error::io(spool_dir(), e))?
            .len();
        Ok(CsvSpool {
            file,
            state: Mutex::new(Writing {
                writer,
                rows: 0,
                header,
                failed: None,
            }),
        })
    }

    /// Appends every row of `other` (a spool of the same columns) after the rows of this one.
    pub fn append_rows_of(&self, other: &CsvSpool) -> Result<()> {
        let (rows, header) = {
            let o = other.state.lock().expect("a spool writer panicked");
            (o.rows, o.header)
        };
        let mut from = other.reader()?;
        std::io::copy(&mut (&mut from).take(header), &mut std::io::sink())
            .map_err(|e| Error::io(spool_dir(), e))?;
        let mut s = self.state.lock().expect("a spool writer panicked");
        if s.failed.is_none() {
            // Every buffered row goes first; the copied rows then land after them (all
            // handles of the file share its end).
            let copied = s.writer.flush().and_then(|()| {
                let mut to = self.file.appender().map_err(std::io::Error::other)?;
                std::io::copy(&mut from, &mut to)
            });
            match copied {
                Ok(_) => s.rows += rows,
                Err(e) => s.failed = Some(e.to_string()),
            }
        }
        Ok(())
    }

    /// Appends one row of CSV cells (buffered; [`CsvSpool::reader`] flushes).
    pub fn push<I: IntoIterator<Item = String>>(&self, cells: I) {
        let mut s = self.state.lock().expect("a spool writer panicked");
        if s.failed.is_some() {
            return;
        }
        match s.writer.write_record(cells) {
            Ok(()) => s.rows += 1,
            Err(e) => s.failed = Some(e.to_string()),
        }
    }

    /// The number of rows appended (without the header).
    pub fn rows(&self) -> usize {
        self.state.lock().expect("a spool writer panicked").rows
    }

    /// The whole CSV text written so far, header first: everything appended is flushed to the
    /// file first. Fails if any write to the spool failed.
    pub fn reader(&self) -> Result<SpoolReader<'_>> {
        let mut s = self.state.lock().expect("a spool writer panicked");
        if s.failed.is_none()
            && let Err(e) = s.writer.flush()
        {
            s.failed = Some(e.to_string());
        }
        match &s.failed {
            Some(why) => Err(Error::io(
                spool_dir(),
                std::io::Error::other(format!("writing a spooled table failed: {why}")),
            )),
            None => Ok(self.file.reader()),
        }
    }

    /// A CSV reader over the rows (the header already read).
    pub fn records(&self) -> Result<csv::Reader<SpoolReader<'_>>> {
        Ok(csv::Reader::from_reader(self.reader()?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spool_reads_back_the_csv_an_in_memory_writer_makes() {
        let cols = vec!["a".to_string(), "b".to_string()];
        let s = CsvSpool::new(&cols).unwrap();
        let rows = [["1", "x,y"], ["2", "say \"hi\""], ["3", ""]];
        let mut expect = csv::Writer::from_writer(Vec::new());
        expect.write_record(&cols).unwrap();
        for r in rows {
            s.push(r.map(str::to_string));
            expect.write_record(r).unwrap();
        }
        let mut text = Vec::new();
        s.reader().unwrap().read_to_end(&mut text).unwrap();
        assert_eq!(text, expect.into_inner().unwrap());
        assert_eq!(s.rows(), 3);
        // Reading does not end writing: a later row is appended after the earlier ones.
        s.push(["4", "z"].map(str::to_string));
        let back: Vec<Vec<String>> = s
            .records()
            .unwrap()
            .records()
            .map(|r| r.unwrap().iter().map(str::to_string).collect())
            .collect();
        assert_eq!(back.len(), 4);
        assert_eq!(back[1], ["2", "say \"hi\""]);
        assert_eq!(back[3], ["4", "z"]);
        // Another spool's rows, then more of this one's, in that order.
        let other = CsvSpool::new(&cols).unwrap();
        other.push(["5", "w"].map(str::to_string));
        s.append_rows_of(&other).unwrap();
        s.push(["6", "v"].map(str::to_string));
        let back: Vec<String> = s
            .records()
            .unwrap()
            .records()
            .map(|r| r.unwrap()[0].to_string())
            .collect();
        assert_eq!(back, ["1", "2", "3", "4", "5", "6"]);
        assert_eq!(s.rows(), 6);
    }
}
