//! Shared by the test files: the real RSscan samples read straight from their zips.
#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

/// The sample `rsscan_barefoot_{n}.zip` in the shared data folder, or `None` (skip printed).
pub fn sample(test: &str, n: usize) -> Option<PathBuf> {
    talus_testkit::shared_or_skip(test, &format!("data/pressure/rsscan_barefoot_{n}.zip"))
}

/// The first entry of a zip file as a stream, with its name and uncompressed size: the local
/// file header (PKWARE APPNOTE 4.3.7: signature, method at byte 8, sizes at 18 and 22, name and
/// extra lengths at 26 and 28), then the deflated (method 8) or stored (0) data.
pub fn zip_entry(path: &Path) -> (String, u64, Box<dyn BufRead>) {
    let mut f = std::fs::File::open(path).expect("open zip");
    let mut h = [0u8; 30];
    f.read_exact(&mut h).expect("zip header");
    assert_eq!(&h[..4], b"PK\x03\x04", "{} is not a zip", path.display());
    let u16_at = |i: usize| u16::from_le_bytes([h[i], h[i + 1]]) as usize;
    let u32_at = |i: usize| u32::from_le_bytes([h[i], h[i + 1], h[i + 2], h[i + 3]]) as u64;
    let (method, size) = (u16_at(8), u32_at(22));
    let mut name = vec![0u8; u16_at(26)];
    f.read_exact(&mut name).expect("zip name");
    let mut extra = vec![0u8; u16_at(28)];
    f.read_exact(&mut extra).expect("zip extra");
    let name = String::from_utf8_lossy(&name).into_owned();
    let stream: Box<dyn BufRead> = match method {
        8 => Box::new(BufReader::with_capacity(
            1 << 16,
            flate2::read::DeflateDecoder::new(f),
        )),
        0 => Box::new(BufReader::new(f.take(size))),
        m => panic!("zip method {m} not handled"),
    };
    (name, size, stream)
}

pub mod synth;

/// The whole first entry as bytes.
pub fn zip_bytes(path: &Path) -> Vec<u8> {
    let (_, size, mut s) = zip_entry(path);
    let mut v = Vec::with_capacity(size as usize);
    s.read_to_end(&mut v).expect("inflate");
    v
}
