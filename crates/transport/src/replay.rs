//! Replay of a recording as a [`Source`].
//!
//! Chunks come out as fast as they are polled, stamped with their *recorded* host times (microseconds
//! since the recording started), so statistics computed from chunk times (rates, intervals) are those
//! of the original session whatever the replay speed. Pacing in real time is the caller's job (the CLI
//! sleeps until `start + t_us / speed`), keeping this crate clock-free.
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::time::Duration;

use crate::recording::{RecordingHeader, RecordingReader, TornTail};
use crate::{Chunk, Clock, Error, Poll, Source};

/// A recording, replayed record by record.
#[derive(Debug)]
pub struct ReplaySource<R: BufRead> {
    reader: RecordingReader<R>,
    records: u64,
}

impl ReplaySource<BufReader<File>> {
    /// Opens a recording file.
    pub fn open(path: &Path) -> Result<Self, Error> {
        let f = File::open(path)
            .map_err(|e| Error::io(format!("cannot open recording {}", path.display()), e))?;
        Self::new(BufReader::new(f))
    }
}

impl<R: BufRead> ReplaySource<R> {
    /// Replays from any buffered reader positioned at the start of a recording.
    pub fn new(input: R) -> Result<Self, Error> {
        Ok(ReplaySource {
            reader: RecordingReader::new(input)?,
            records: 0,
        })
    }

    /// The recording's header.
    pub fn header(&self) -> &RecordingHeader {
        self.reader.header()
    }

    /// A torn last record, once the replay has reached the end.
    pub fn torn_tail(&self) -> Option<TornTail> {
        self.reader.torn_tail()
    }

    /// Records replayed so far.
    pub fn records(&self) -> u64 {
        self.records
    }

    /// The next chunk without the [`Source`] ceremony (`None` at the end).
    pub fn next_chunk(&mut self) -> Result<Option<Chunk>, Error> {
        match self.reader.next_record()? {
            Some(r) => {
                self.records += 1;
                Ok(Some(Chunk {
                    t_us: r.t_us,
                    bytes: r.stream_bytes(),
                }))
            }
            None => Ok(None),
        }
    }
}

impl<R: BufRead> Source for ReplaySource<R> {
    fn poll(&mut self, _clock: &dyn Clock, _timeout: Duration) -> Result<Poll, Error> {
        Ok(match self.next_chunk()? {
            Some(c) => Poll::Data(c),
            None => Poll::End,
        })
    }
}
