//! A file written past the page cache (`O_DIRECT`), for the atomic writer (`write_atomic`).
//!
//! A buffered write copies every byte into the page cache, into pages the kernel allocates
//! for it as the file grows: on the machines Marrow is measured on a fresh page costs 3 to
//! 4 µs, so the 85 MB of spot_dense's N = 256 `.mlat` cost the writing thread about 21 000
//! of them, more CPU time than making the bytes. Written direct, the bytes go from a few
//! reused blocks of this writer's own to the disk, and the thread that hands a block over
//! goes on at once: a helper thread, which spends its time waiting on the disk, writes it.
//!
//! The blocks are [`BLOCK`] bytes at an address, file offset and length that are multiples
//! of [`ALIGN`], as `O_DIRECT` asks; the last one is written padded to [`ALIGN`] and the file
//! then cut to its length. Where the file system refuses direct I/O (tmpfs, some network
//! file systems) the same blocks are written through the page cache instead.

use std::fs::File;
use std::io::Write;
use std::path::Path;
use std::sync::mpsc;

/// Alignment of a direct write's address, offset and length (the largest logical block
/// size of common disks).
const ALIGN: usize = 4096;
/// Bytes of a block handed to the disk at once.
const BLOCK: usize = 1 << 20;
/// Blocks the helper may hold (being written or waiting) before a writer waits for one:
/// with the one being filled, 3 MiB at most.
const IN_FLIGHT: usize = 2;

/// A buffer of [`BLOCK`] bytes at an [`ALIGN`]ed address, `len` of them used (none at all
/// where made by `Default`: the place of a block handed over).
#[derive(Default)]
struct Block {
    mem: Vec<u8>,
    at: usize,
    len: usize,
}

impl Block {
    fn new() -> Block {
        let mem = vec![0u8; BLOCK + ALIGN];
        let at = mem.as_ptr().align_offset(ALIGN);
        Block { mem, at, len: 0 }
    }
}

/// A file being written direct: filled a block at a time, each full block written by a
/// helper thread while the next fills.
pub(crate) struct DirectFile {
    block: Block,
    jobs: Option<mpsc::SyncSender<Block>>,
    /// Blocks the helper has written, to be filled again.
    done: mpsc::Receiver<Block>,
    /// The helper: it gives back the file when the jobs end, or the first error.
    helper: Option<std::thread::JoinHandle<std::io::Result<File>>>,
    /// Blocks made so far (at most `IN_FLIGHT + 1`).
    made: usize,
    len: u64,
}

impl DirectFile {
    /// Creates (or truncates) `path` for direct writing. An error of kind `Unsupported`
    /// (or the system's `EINVAL`) means this file system does not take direct I/O.
    pub(crate) fn create(path: &Path) -> std::io::Result<DirectFile> {
        let file = open_direct(path)?;
        let (jobs, todo) = mpsc::sync_channel::<Block>(IN_FLIGHT - 1);
        let (give_back, done) = mpsc::channel::<Block>();
        let path = path.to_owned();
        let helper = std::thread::Builder::new()
            .name("marrow-direct-io".into())
            .spawn(move || write_blocks(file, &path, todo, give_back))?;
        Ok(DirectFile {
            block: Block::new(),
            jobs: Some(jobs),
            done,
            helper: Some(helper),
            made: 1,
            len: 0,
        })
    }

    /// Hands the block being filled to the helper and takes an empty one.
    fn hand_over(&mut self) -> std::io::Result<()> {
        let next = match self.done.try_recv() {
            Ok(b) => b,
            Err(_) if self.made <= IN_FLIGHT => {
                self.made += 1;
                Block::new()
            }
            Err(_) => match self.done.recv() {
                Ok(b) => b,
                Err(_) => return Err(self.failure()),
            },
        };
        let full = std::mem::replace(&mut self.block, next);
        let sent = self.jobs.as_ref().map(|j| j.send(full));
        match sent {
            Some(Ok(())) => Ok(()),
            _ => Err(self.failure()),
        }
    }

    /// Ends the helper's queue and waits for it: the file, or the helper's error.
    fn stop(&mut self) -> std::io::Result<File> {
        self.jobs = None;
        match self.helper.take().map(|h| h.join()) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(std::io::Error::other("the direct write thread panicked")),
            None => Err(std::io::Error::other("the direct write thread stopped")),
        }
    }

    /// The helper's error, once it has stopped (a send to it or a block from it failed).
    fn failure(&mut self) -> std::io::Error {
        match self.stop() {
            Err(e) => e,
            Ok(_) => std::io::Error::other("the direct write thread stopped"),
        }
    }

    /// Writes the last block, cuts the file to its length and syncs it.
    pub(crate) fn finish(mut self) -> std::io::Result<()> {
        if self.block.len > 0 {
            let last = std::mem::take(&mut self.block);
            if self
                .jobs
                .as_ref()
                .map(|j| j.send(last))
                .is_none_or(|s| s.is_err())
            {
                return Err(self.failure());
            }
        }
        let file = self.stop()?;
        file.set_len(self.len)?;
        file.sync_all()
    }
}

impl Write for DirectFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let b = &mut self.block;
        let n = buf.len().min(BLOCK - b.len);
        b.mem[b.at + b.len..b.at + b.len + n].copy_from_slice(&buf[..n]);
        b.len += n;
        self.len += n as u64;
        if b.len == BLOCK {
            self.hand_over()?;
        }
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Drop for DirectFile {
    fn drop(&mut self) {
        // a write given up part way: the helper stops with its queue
        if self.helper.is_some() {
            let _ = self.stop();
        }
    }
}

/// The helper thread: writes each block given, padded to [`ALIGN`] (the padding is cut
/// when the file is finished), and gives it back; then gives back the file. Where the file
/// system refuses the first direct write (it opened the file but takes no direct I/O), the
/// file is opened again through the page cache and the writes go on there.
fn write_blocks(
    mut file: File,
    path: &Path,
    todo: mpsc::Receiver<Block>,
    give_back: mpsc::Sender<Block>,
) -> std::io::Result<File> {
    let mut first = true;
    for mut b in todo {
        let padded = b.len.next_multiple_of(ALIGN);
        b.mem[b.at + b.len..b.at + padded].fill(0);
        let bytes = &b.mem[b.at..b.at + padded];
        match file.write_all(bytes) {
            Ok(()) => {}
            Err(e) if first && refused(&e) => {
                file = std::fs::OpenOptions::new().write(true).open(path)?;
                file.write_all(bytes)?;
            }
            Err(e) => return Err(e),
        }
        first = false;
        b.len = 0;
        let _ = give_back.send(b);
    }
    Ok(file)
}

/// Whether an error says the file system does not take direct I/O.
pub(crate) fn refused(e: &std::io::Error) -> bool {
    e.kind() == std::io::ErrorKind::InvalidInput || e.kind() == std::io::ErrorKind::Unsupported
}

#[cfg(target_os = "linux")]
fn open_direct(path: &Path) -> std::io::Result<File> {
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .custom_flags(libc::O_DIRECT)
        .open(path)
}

#[cfg(not(target_os = "linux"))]
fn open_direct(_: &Path) -> std::io::Result<File> {
    Err(std::io::ErrorKind::Unsupported.into())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Files of no bytes, a few, exactly a block and a block and a few come out at their
    /// length with their bytes (the last block's padding cut).
    #[cfg(target_os = "linux")]
    #[test]
    fn every_length_comes_out_exact() {
        let dir = std::env::temp_dir().join(format!("marrow-direct-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for len in [0, 3, ALIGN, BLOCK, BLOCK + 5, 3 * BLOCK + ALIGN + 1] {
            let path = dir.join(format!("{len}.bin"));
            let bytes: Vec<u8> = (0..len).map(|i| (i % 251) as u8).collect();
            let mut f = DirectFile::create(&path).unwrap();
            // in pieces that straddle the blocks
            for piece in bytes.chunks(1_000_003) {
                f.write_all(piece).unwrap();
            }
            f.finish().unwrap();
            assert!(std::fs::read(&path).unwrap() == bytes, "{len} bytes");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A block the file system refuses to write direct (at an address direct I/O does not
    /// take) is written through the page cache, and so is what follows it.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_refused_direct_write_goes_through_the_page_cache() {
        let dir = std::env::temp_dir().join(format!("marrow-refused-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("refused.bin");
        let (jobs, todo) = mpsc::sync_channel(4);
        let (give_back, _done) = mpsc::channel();
        for (k, text) in [b"hello".as_slice(), b"world"].into_iter().enumerate() {
            let mut b = Block::new();
            // off the alignment by one byte
            b.at += 1;
            let n = if k == 0 { ALIGN } else { text.len() };
            b.mem[b.at..b.at + text.len()].copy_from_slice(text);
            b.len = n;
            jobs.send(b).unwrap();
        }
        drop(jobs);
        let file = write_blocks(open_direct(&path).unwrap(), &path, todo, give_back).unwrap();
        file.set_len((ALIGN + 5) as u64).unwrap();
        let got = std::fs::read(&path).unwrap();
        assert_eq!(&got[..5], b"hello");
        assert!(got[5..ALIGN].iter().all(|&x| x == 0));
        assert_eq!(&got[ALIGN..], b"world");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
