//! A last-in, first-out store of fixed-width records in an anonymous temporary file: the
//! navigation's workspace for recordings of any length.
//!
//! Pushes collect in a memory buffer of [`CHUNK`] records that is appended to the file
//! when full; pops read the file back a chunk at a time from its end. Memory stays at two
//! chunks whatever the number of records; the file (deleted when the store is dropped,
//! or by the operating system if the process dies) grows by the record width per record:
//! for the navigation's epochs about 4 kB per second of recording at the default 1 Hz
//! epoch rate, i.e. 15 MB per hour.

use crate::nav::workspace::{FixedRecord, LifoStore};
use std::io::{Read, Seek, SeekFrom, Write};

/// Records per buffer.
pub const CHUNK: usize = 256;

/// A file-backed [`LifoStore`].
pub struct SpillStack<T> {
    file: Option<std::fs::File>,
    /// Records in the file.
    on_disk: usize,
    /// Records in memory, after those on disk.
    buffer: Vec<T>,
    scratch: Vec<f64>,
    bytes: Vec<u8>,
}

impl<T: FixedRecord> SpillStack<T> {
    /// An empty store; the temporary file is made with the first full chunk, in the
    /// system's temporary directory (`TMPDIR`).
    pub fn new() -> Self {
        SpillStack {
            file: None,
            on_disk: 0,
            buffer: Vec::with_capacity(CHUNK),
            scratch: Vec::with_capacity(CHUNK * T::WIDTH),
            bytes: Vec::new(),
        }
    }

    /// Bytes in the temporary file.
    pub fn disk_bytes(&self) -> u64 {
        (self.on_disk * T::WIDTH * 8) as u64
    }

    fn spill(&mut self) -> std::io::Result<()> {
        if self.file.is_none() {
            self.file = Some(tempfile::tempfile()?);
        }
        self.scratch.clear();
        for r in self.buffer.drain(..) {
            r.encode(&mut self.scratch);
        }
        self.bytes.clear();
        for v in &self.scratch {
            self.bytes.extend_from_slice(&v.to_le_bytes());
        }
        let end = self.disk_bytes();
        let file = self.file.as_mut().expect("made above");
        file.seek(SeekFrom::Start(end))?;
        file.write_all(&self.bytes)?;
        self.on_disk += self.scratch.len() / T::WIDTH;
        Ok(())
    }

    fn unspill(&mut self) -> std::io::Result<()> {
        let count = self.on_disk.min(CHUNK);
        let first = self.on_disk - count;
        let file = self.file.as_mut().expect("records on disk");
        file.seek(SeekFrom::Start((first * T::WIDTH * 8) as u64))?;
        self.bytes.resize(count * T::WIDTH * 8, 0);
        file.read_exact(&mut self.bytes)?;
        self.scratch.clear();
        self.scratch.extend(
            self.bytes
                .chunks_exact(8)
                .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))),
        );
        self.buffer
            .extend(self.scratch.chunks_exact(T::WIDTH).map(T::decode));
        self.on_disk = first;
        Ok(())
    }
}

impl<T: FixedRecord> Default for SpillStack<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: FixedRecord> LifoStore<T> for SpillStack<T> {
    fn push(&mut self, item: T) -> std::io::Result<()> {
        if self.buffer.len() == CHUNK {
            self.spill()?;
        }
        self.buffer.push(item);
        Ok(())
    }

    fn pop(&mut self) -> std::io::Result<Option<T>> {
        if self.buffer.is_empty() && self.on_disk > 0 {
            self.unspill()?;
        }
        Ok(self.buffer.pop())
    }

    fn len(&self) -> usize {
        self.on_disk + self.buffer.len()
    }

    fn memory_bytes(&self) -> usize {
        self.buffer.capacity() * std::mem::size_of::<T>()
            + self.scratch.capacity() * 8
            + self.bytes.capacity()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Debug, PartialEq)]
    struct Pair(f64, f64);

    impl FixedRecord for Pair {
        const WIDTH: usize = 2;
        fn encode(&self, out: &mut Vec<f64>) {
            out.extend_from_slice(&[self.0, self.1]);
        }
        fn decode(v: &[f64]) -> Self {
            Pair(v[0], v[1])
        }
    }

    #[test]
    fn pops_in_reverse_order_across_chunks_and_interleaved_pushes() {
        let mut s = SpillStack::<Pair>::new();
        let n = 3 * CHUNK + 17;
        for i in 0..n {
            s.push(Pair(i as f64, -(i as f64) / 3.0)).unwrap();
        }
        assert_eq!(s.len(), n);
        assert!(s.disk_bytes() > 0);
        for i in (CHUNK..n).rev() {
            assert_eq!(s.pop().unwrap(), Some(Pair(i as f64, -(i as f64) / 3.0)));
        }
        // Pushing again after popping keeps the order.
        s.push(Pair(-1.0, 0.5)).unwrap();
        assert_eq!(s.pop().unwrap(), Some(Pair(-1.0, 0.5)));
        for i in (0..CHUNK).rev() {
            assert_eq!(s.pop().unwrap().unwrap().0, i as f64);
        }
        assert_eq!(s.pop().unwrap(), None);
        assert!(s.is_empty());
        assert!(s.memory_bytes() < 4 * CHUNK * 2 * 8 + 4096);
    }
}
