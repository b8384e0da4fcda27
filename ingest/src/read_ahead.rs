//! A block source that reads and decodes ahead on a thread of its own, so that the file's
//! decompression and decoding overlap with the caller's work on the previous blocks.

use std::path::Path;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use crate::error::Result;
use crate::recording::{BlockSource, ReadOptions, RecordingInfo, SampleBlock, open_recording};

/// Blocks decoded ahead of the caller: one being decoded, this many waiting. Memory is this
/// many blocks more than a plain source holds, whatever the record length.
pub const READ_AHEAD_BLOCKS: usize = 2;

/// Opens a recording as [`open_recording`] does, on a new thread that reads and decodes up to
/// [`READ_AHEAD_BLOCKS`] blocks ahead of the caller.
///
/// The source yields the same blocks, errors and end as the one [`open_recording`] returns, in
/// the same order; an error opening the file is returned here. After the end or an error,
/// `next_block` returns `Ok(None)`. Dropping the source stops the thread (after the block it
/// is decoding) and waits for it.
pub fn open_read_ahead(path: &Path, opts: &ReadOptions) -> Result<Box<dyn BlockSource>> {
    let (opened_tx, opened_rx) = sync_channel::<Result<RecordingInfo>>(1);
    let (blocks_tx, blocks_rx) = sync_channel(READ_AHEAD_BLOCKS);
    let (file, opts) = (path.to_path_buf(), opts.clone());
    let reader = std::thread::Builder::new()
        .name("ingest-read-ahead".into())
        .spawn(move || read(&file, &opts, opened_tx, blocks_tx))
        .map_err(|source| crate::Error::Io {
            file: path.to_path_buf(),
            source,
        })?;
    let mut source = ReadAhead {
        info: None,
        blocks: Some(blocks_rx),
        reader: Some(reader),
        done: false,
    };
    match opened_rx.recv() {
        Ok(Ok(info)) => {
            source.info = Some(info);
            Ok(Box::new(source))
        }
        Ok(Err(e)) => Err(e),
        // The thread ended without a word: it panicked, and stopping it hands the panic on.
        Err(_) => {
            source.stop();
            unreachable!("a read-ahead thread that sends nothing has panicked")
        }
    }
}

/// The reader thread: opens the recording, reports the result, then sends blocks until the
/// end, an error, or the receiver is gone.
fn read(
    path: &Path,
    opts: &ReadOptions,
    opened: SyncSender<Result<RecordingInfo>>,
    blocks: SyncSender<Result<Option<SampleBlock>>>,
) {
    let mut source = match open_recording(path, opts) {
        Ok(s) => {
            if opened.send(Ok(s.info().clone())).is_err() {
                return;
            }
            s
        }
        Err(e) => {
            let _ = opened.send(Err(e));
            return;
        }
    };
    loop {
        let next = source.next_block();
        let last = !matches!(next, Ok(Some(_)));
        if blocks.send(next).is_err() || last {
            return;
        }
    }
}

struct ReadAhead {
    /// Set once the thread has opened the file.
    info: Option<RecordingInfo>,
    blocks: Option<Receiver<Result<Option<SampleBlock>>>>,
    reader: Option<JoinHandle<()>>,
    done: bool,
}

impl ReadAhead {
    /// Stops the thread and waits for it; hands a panic of the thread on to the caller.
    fn stop(&mut self) {
        self.blocks = None;
        if let Some(reader) = self.reader.take()
            && let Err(panic) = reader.join()
            && !std::thread::panicking()
        {
            std::panic::resume_unwind(panic);
        }
    }
}

impl BlockSource for ReadAhead {
    fn info(&self) -> &RecordingInfo {
        self.info.as_ref().expect("set when the source was opened")
    }

    fn next_block(&mut self) -> Result<Option<SampleBlock>> {
        if self.done {
            return Ok(None);
        }
        let received = self.blocks.as_ref().map(Receiver::recv);
        match received {
            Some(Ok(next)) => {
                if !matches!(next, Ok(Some(_))) {
                    self.done = true;
                    self.stop();
                }
                next
            }
            // The thread stopped without sending the end: it panicked.
            _ => {
                self.done = true;
                self.stop();
                unreachable!("a read-ahead thread that stops early has panicked")
            }
        }
    }
}

impl Drop for ReadAhead {
    fn drop(&mut self) {
        self.stop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::{fixtures_dir, generate_bad_corpus};

    /// What a source yields, errors as their messages: the opening, then every block up to and
    /// including the end or the first error, then one more call.
    type Trace = (
        std::result::Result<RecordingInfo, String>,
        Vec<std::result::Result<Option<SampleBlock>, String>>,
    );

    fn trace(opened: Result<Box<dyn BlockSource>>) -> Trace {
        let mut source = match opened {
            Ok(s) => s,
            Err(e) => return (Err(e.to_string()), Vec::new()),
        };
        let info = source.info().clone();
        let mut out = Vec::new();
        loop {
            let next = source.next_block().map_err(|e| e.to_string());
            let last = !matches!(next, Ok(Some(_)));
            out.push(next);
            if last {
                break;
            }
        }
        out.push(source.next_block().map_err(|e| e.to_string()));
        (Ok(info), out)
    }

    fn small_blocks() -> ReadOptions {
        ReadOptions {
            block_samples: 37,
            ..ReadOptions::default()
        }
    }

    #[test]
    fn yields_what_the_plain_source_yields_for_good_and_bad_files() {
        let dir = tempfile::tempdir().unwrap();
        generate_bad_corpus(dir.path());
        let mut files: Vec<_> = std::fs::read_dir(dir.path().join("recordings"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.push(fixtures_dir().join("three-mass/runs/decay-disk1.mcap"));
        files.push(fixtures_dir().join("python-mcap/two-groups.mcap"));
        files.push(dir.path().join("absent.mcap"));
        files.sort();
        let mut n_errors = 0;
        for file in &files {
            let plain = trace(open_recording(file, &small_blocks()));
            let ahead = trace(open_read_ahead(file, &small_blocks()));
            assert_eq!(ahead, plain, "{}", file.display());
            n_errors +=
                plain.1.iter().filter(|b| b.is_err()).count() + usize::from(plain.0.is_err());
        }
        assert!(
            n_errors >= 5,
            "the corpus gives errors to compare ({n_errors})"
        );
    }

    #[test]
    fn dropping_the_source_early_stops_the_reader() {
        let file = fixtures_dir().join("three-mass/runs/decay-disk1.mcap");
        for blocks_read in 0..3 {
            let mut source = open_read_ahead(&file, &small_blocks()).unwrap();
            for _ in 0..blocks_read {
                assert!(source.next_block().unwrap().is_some());
            }
            // Returns once the thread has stopped; a thread left blocked would hang the test.
            drop(source);
        }
    }
}
