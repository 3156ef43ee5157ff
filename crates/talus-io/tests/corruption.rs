//! Property test: random corruptions of the shared trial files (cut, flipped bytes, lines
//! duplicated, dropped or swapped, columns swapped, fields replaced by hostile numbers; for
//! C3D, bytes cut, flipped, duplicated, dropped or overwritten with hostile words). Every
//! reader either returns data that keeps the promises of `talus_io::validate` (checked by
//! `common::invariants`, independently of the readers) or an error naming the file and a
//! place inside it, and never panics.
//!
//! Cases per test: `PROPTEST_CASES` (proptest's default, 256, when unset: a few seconds). Each
//! test prints how many corrupted files were read and how many refused, by error kind.

mod common;
use common::invariants;
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, TestRunner};
use std::collections::BTreeMap;
use std::sync::Mutex;
use talus_io::*;
use talus_testkit::corrupt::{TextEdit, apply_text, text_edit};

const TRC: [&str; 2] = [
    "data/opensim/subject01_gait2354/subject01_walk1.trc",
    "data/opensim/subject01_gait2354/subject01_static.trc",
];
const STO: [&str; 3] = [
    "data/opensim/subject01_gait2354/subject01_walk1_grf.mot",
    "data/opensim/reference/subject01_gait2354/subject01_walk1_ik.mot",
    "data/opensim/subject01_gait2354/std_ik/std_subject01_walk1_ik.mot",
];
const C3D: &str = "data/c3d/walking5.c3d";

/// One edit of a binary file.
#[derive(Debug, Clone)]
enum ByteEdit {
    Truncate(Index),
    Flip(Index, u8),
    /// Flip a byte of the header and parameter section (the first 8 kB).
    FlipHead(Index, u8),
    /// Insert a copy of `len` bytes from the index.
    Duplicate(Index, usize),
    Drop(Index, usize),
    /// Overwrite 4 aligned bytes with a hostile float (NaN, inf, huge, negative residual).
    PutF32(Index, f32),
    /// Overwrite 2 aligned bytes of the head with a hostile 16-bit word.
    PutI16(Index, i16),
}

fn byte_edit() -> impl Strategy<Value = ByteEdit> {
    let idx = any::<Index>;
    let floats = prop::sample::select(
        &[
            f32::NAN,
            f32::INFINITY,
            -f32::INFINITY,
            1e30,
            1e7,
            -1.0,
            0.0,
            2e6,
        ][..],
    );
    let words = prop::sample::select(&[0i16, -1, 1, 2, 0x7fff, -0x8000, 0x5050, 1103, 4][..]);
    prop_oneof![
        idx().prop_map(ByteEdit::Truncate),
        (idx(), 1u8..=255).prop_map(|(i, m)| ByteEdit::Flip(i, m)),
        (idx(), 1u8..=255).prop_map(|(i, m)| ByteEdit::FlipHead(i, m)),
        (idx(), 1usize..2048).prop_map(|(i, n)| ByteEdit::Duplicate(i, n)),
        (idx(), 1usize..2048).prop_map(|(i, n)| ByteEdit::Drop(i, n)),
        (idx(), floats).prop_map(|(i, v)| ByteEdit::PutF32(i, v)),
        (idx(), words).prop_map(|(i, v)| ByteEdit::PutI16(i, v)),
    ]
}

fn apply_bytes(bytes: &[u8], edit: &ByteEdit) -> Vec<u8> {
    let mut b = bytes.to_vec();
    let len = b.len();
    if len == 0 {
        return b;
    }
    match *edit {
        ByteEdit::Truncate(i) => b.truncate(i.index(len + 1)),
        ByteEdit::Flip(i, m) => b[i.index(len)] ^= m,
        ByteEdit::FlipHead(i, m) => b[i.index(len.min(8192))] ^= m,
        ByteEdit::Duplicate(i, n) => {
            let at = i.index(len);
            let chunk = b[at..(at + n).min(len)].to_vec();
            b.splice(at..at, chunk);
        }
        ByteEdit::Drop(i, n) => {
            let at = i.index(len);
            b.drain(at..(at + n).min(len));
        }
        ByteEdit::PutF32(i, v) if len >= 4 => {
            let at = i.index(len / 4) * 4;
            b[at..at + 4].copy_from_slice(&v.to_le_bytes());
        }
        ByteEdit::PutI16(i, v) if len >= 2 => {
            let at = i.index(len.min(8192) / 2) * 2;
            b[at..at + 2].copy_from_slice(&v.to_le_bytes());
        }
        _ => {}
    }
    b
}

/// What the corrupted files gave: "read" or the error's kind.
#[derive(Default)]
struct Tally(Mutex<BTreeMap<String, usize>>);

impl Tally {
    /// Counts a reading: `None` when it returned data.
    fn count(&self, error: Option<&IoError>) {
        let key = match error {
            None => "read".to_string(),
            Some(IoError::Invalid { rule, .. }) => format!("Invalid({rule:?})"),
            Some(IoError::Parse { .. }) => "Parse".into(),
            Some(IoError::Binary { .. }) => "Binary".into(),
            Some(IoError::Format { .. }) => "Format".into(),
            Some(IoError::Io { .. }) => "Io".into(),
        };
        *self.0.lock().unwrap().entry(key).or_default() += 1;
    }

    fn print(&self, what: &str) {
        let m = self.0.lock().unwrap();
        let total: usize = m.values().sum();
        eprintln!("{what}: {total} corrupted files: {m:?}");
    }
}

/// Runs `check` on `PROPTEST_CASES` lists of 1-4 edits of `inputs` (chosen among them);
/// a failing case is shrunk and reported.
fn run<E: std::fmt::Debug + Clone, I: Sync>(
    what: &str,
    inputs: &[I],
    edits: impl Strategy<Value = E>,
    check: impl Fn(&I, &[E], &Tally) -> Result<(), TestCaseError>,
) {
    let tally = Tally::default();
    // A failing case is printed shrunk; there is no source file to persist it beside.
    let config = Config {
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner = TestRunner::new(config);
    let strategy = (any::<Index>(), prop::collection::vec(edits, 1..=4));
    let result = runner.run(&strategy, |(which, edits)| {
        check(&inputs[which.index(inputs.len())], &edits, &tally)
    });
    tally.print(what);
    if let Err(e) = result {
        panic!("{what}: {e}");
    }
}

/// Checks one reading: the promises on `Ok`, the file and place on `Err`.
fn judge<T>(
    r: Result<T, IoError>,
    name: &str,
    len: usize,
    promises: impl Fn(&T) -> Result<(), String>,
    tally: &Tally,
) -> Result<(), TestCaseError> {
    match &r {
        Ok(v) => promises(v).map_err(TestCaseError::fail)?,
        Err(e) => invariants::check_error(e, name, len).map_err(TestCaseError::fail)?,
    }
    tally.count(r.as_ref().err());
    Ok(())
}

fn load_texts(files: &[&str]) -> Option<Vec<String>> {
    files
        .iter()
        .map(|f| Some(std::fs::read_to_string(common::shared_file(f)?).unwrap()))
        .collect()
}

fn corrupt_text(text: &str, edits: &[TextEdit]) -> String {
    edits
        .iter()
        .fold(text.to_string(), |t, e| apply_text(&t, e))
}

#[test]
fn corrupted_trc_files() {
    let Some(texts) = load_texts(&TRC) else {
        return;
    };
    run("trc", &texts, text_edit(), |text, edits, tally| {
        let t = corrupt_text(text, edits);
        let n = t.lines().count();
        judge(
            parse_trc(&t, "c.trc"),
            "c.trc",
            n,
            invariants::check_trc,
            tally,
        )
    });
}

#[test]
fn corrupted_sto_files() {
    let Some(texts) = load_texts(&STO) else {
        return;
    };
    run("sto/mot", &texts, text_edit(), |text, edits, tally| {
        let t = corrupt_text(text, edits);
        let n = t.lines().count();
        judge(
            parse_sto(&t, "c.mot"),
            "c.mot",
            n,
            invariants::check_table,
            tally,
        )
    });
}

#[test]
fn corrupted_c3d_files() {
    let Some(p) = common::shared_file(C3D) else {
        return;
    };
    let bytes = vec![std::fs::read(p).unwrap()];
    run("c3d", &bytes, byte_edit(), |b, edits, tally| {
        let b = edits.iter().fold(b.clone(), |b, e| apply_bytes(&b, e));
        judge(
            parse_c3d(&b, "c.c3d"),
            "c.c3d",
            b.len(),
            invariants::check_c3d,
            tally,
        )
    });
}
