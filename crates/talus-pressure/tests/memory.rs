//! A 16 MB RSscan sample read from a file needs about twice its size (8-byte values for
//! ~4-byte fields): the peak of the bytes allocated while reading, counted by this test
//! binary's allocator.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static NOW: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let now = NOW.fetch_add(l.size(), Ordering::SeqCst) + l.size();
        PEAK.fetch_max(now, Ordering::SeqCst);
        // SAFETY: the caller's layout, passed on.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        NOW.fetch_sub(l.size(), Ordering::SeqCst);
        // SAFETY: `p` came from `alloc` with this layout.
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn reading_a_16_mb_sample_needs_about_twice_its_size() {
    let Some(zip) = common::sample("reading_a_16_mb_sample_needs_about_twice_its_size", 1) else {
        return;
    };
    let path =
        std::env::temp_dir().join(format!("talus-pressure-memory-{}.txt", std::process::id()));
    std::fs::write(&path, common::zip_bytes(&zip)).unwrap();
    let size = std::fs::metadata(&path).unwrap().len() as f64;
    let settings = talus_pressure::PlateSettings {
        pitch_mm: Some([7.62, 5.08]),
        unit: Some(talus_pressure::Unit::Newton),
        rate_hz: None,
    };
    let before = NOW.load(Ordering::SeqCst);
    PEAK.store(before, Ordering::SeqCst);
    let rec = talus_pressure::read_file(&path, &settings);
    let peak = (PEAK.load(Ordering::SeqCst) - before) as f64;
    std::fs::remove_file(&path).unwrap();
    let rec = rec.unwrap();
    // The values alone are 8 bytes x 4,015,872 = 32.1 MB (1.99 x the file); the reserve
    // after the first frame adds 2 %, the line buffer and times a few kB: 2.1 x bounds it.
    let values = (rec.values.len() * 8) as f64;
    eprintln!(
        "file {size} B, values {values} B, peak while reading {peak} B ({:.3} x)",
        peak / size
    );
    assert!(peak <= 2.1 * size, "peak {peak} B for a {size} B file");
}
