//! Truncated, garbled and header-less versions of the real files (made in memory): errors must
//! name the file and the line (text) or byte offset (C3D), and nothing may panic.

mod common;
use common::*;
use talus_io::*;

const GRF: &str = "data/opensim/subject01_gait2354/subject01_walk1_grf.mot";
const WALK: &str = "data/opensim/subject01_gait2354/subject01_walk1.trc";
const C3D: &str = "data/c3d/walking5.c3d";

fn read(rel: &str) -> Option<String> {
    Some(std::fs::read_to_string(shared_file(rel)?).unwrap())
}

/// Replaces the `field`-th whitespace-separated field of 1-based line `line` with `with`.
fn garble(text: &str, line: usize, field: usize, with: &str) -> String {
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            if i + 1 == line {
                let mut f: Vec<&str> = l.split('\t').collect();
                f[field] = with;
                f.join("\t")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn cut_half(text: &str) -> &str {
    let mut n = text.len() / 2;
    while !text.is_char_boundary(n) {
        n -= 1;
    }
    &text[..n]
}

#[test]
fn sto_truncated_garbled_headerless() {
    let Some(text) = read(GRF) else { return };
    let name = "subject01_walk1_grf.mot";
    // Cut at half: either the cut ends a line (fewer rows than nRows, line 3, says) or it
    // splits a row (error at the last line, which has too few fields).
    let half = cut_half(&text);
    let last_line = half.lines().count();
    let last = half.lines().last().unwrap();
    let e = parse_sto(half, name).unwrap_err();
    assert_eq!(e.path(), name);
    if last.split_whitespace().count() == 19 {
        assert_eq!(e.rule(), Some(Rule::Count), "{e}");
        assert_eq!((e.line(), e.label()), (Some(3), Some("nRows")), "{e}");
    } else {
        assert_eq!(e.line(), Some(last_line), "{e}");
        assert!(e.to_string().contains("fields, expected 19"), "{e}");
    }
    // Garbage in line 20, field 6 (0-based 5 -> column 6, 'ground_force_py').
    let bad = garble(&text, 20, 5, "1.2.3");
    let e = parse_sto(&bad, name).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("{name}:20: column 6 ('ground_force_py'): cannot parse '1.2.3' as a number")
    );
    // Header dropped.
    let end = text.lines().position(|l| l.trim() == "endheader").unwrap();
    let headerless: String = text.lines().skip(end + 1).collect::<Vec<_>>().join("\n");
    let e = parse_sto(&headerless, name).unwrap_err();
    assert_eq!(e.line(), Some(1));
    assert!(
        e.to_string()
            .starts_with(&format!("{name}:1: no 'endheader'")),
        "{e}"
    );
    // Empty input.
    assert_eq!(parse_sto("", name).unwrap_err().line(), Some(1));
}

#[test]
fn trc_truncated_garbled_headerless() {
    let Some(text) = read(WALK) else { return };
    let name = "subject01_walk1.trc";
    // Cut at half: the rows read are fewer than NumFrames (line 3, column 3) says.
    let half = cut_half(&text);
    let rows = half.lines().skip(6).count();
    let e = parse_trc(half, name).unwrap_err();
    assert_eq!(e.rule(), Some(Rule::Count), "{e}");
    assert_eq!((e.line(), e.label()), (Some(3), Some("NumFrames")), "{e}");
    assert_eq!(
        e.to_string(),
        format!(
            "{name}:3: column 3 ('NumFrames'): the header says 151 frames, but the file has {rows} data rows"
        )
    );
    // Garbage in data line 10, field 6 (0-based; column 7 = 'L.ASIS' Y2).
    let bad = garble(&text, 10, 6, "abc");
    let e = parse_trc(&bad, name).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("{name}:10: column 7 ('L.ASIS' Y2): cannot parse 'abc' as a number")
    );
    // Header dropped (first 5 lines).
    let headerless: String = text.lines().skip(5).collect::<Vec<_>>().join("\n");
    let e = parse_trc(&headerless, name).unwrap_err();
    assert_eq!(e.line(), Some(1));
    assert!(e.to_string().contains("PathFileType"), "{e}");
    // Only the first three header lines.
    let short: String = text.lines().take(3).collect::<Vec<_>>().join("\n");
    let e = parse_trc(&short, name).unwrap_err();
    assert_eq!(e.line(), Some(4), "{e}");
    // A bad DataRate names line 3.
    let e = parse_trc(&garble(&text, 3, 0, "fast"), name).unwrap_err();
    assert_eq!(e.line(), Some(3), "{e}");
}

#[test]
fn c3d_truncated_and_garbled() {
    let Some(p) = shared_file(C3D) else { return };
    let bytes = std::fs::read(p).unwrap();
    let name = "walking5.c3d";
    // Cut at half: the data section is too short.
    let e = parse_c3d(&bytes[..bytes.len() / 2], name).unwrap_err();
    assert_eq!(e.path(), name);
    match &e {
        IoError::Binary { msg, .. } => assert!(msg.contains("truncated"), "{e}"),
        other => panic!("expected a Binary error, got {other}"),
    }
    // Processor byte garbled.
    let mut b = bytes.clone();
    let pstart = (b[0] as usize - 1) * 512;
    b[pstart + 3] = 0;
    let e = parse_c3d(&b, name).unwrap_err();
    assert!(
        matches!(e, IoError::Binary { offset, .. } if offset == pstart + 3),
        "{e}"
    );
    // Group id -128 in the first parameter record (found by fuzzing: it overflowed a negation).
    let mut b = bytes.clone();
    b[pstart + 5] = 0x80;
    let _ = parse_c3d(&b, name);
    // Header only / empty.
    assert!(parse_c3d(&bytes[..512], name).is_err());
    assert!(parse_c3d(&[], name).is_err());
    // Deterministic random corruption of header and parameter bytes: must never panic.
    let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let data_start = 512 * (u16::from_le_bytes([bytes[16], bytes[17]]) as usize - 1);
    let mut errors = 0;
    for _ in 0..300 {
        let mut b = bytes[..data_start + 4096.min(bytes.len() - data_start)].to_vec();
        for _ in 0..4 {
            let i = (next() as usize) % data_start;
            b[i] = next() as u8;
        }
        if parse_c3d(&b, name).is_err() {
            errors += 1;
        }
    }
    // The cut data section makes every corrupted copy fail (with an error, not a panic).
    assert_eq!(errors, 300);
}

#[test]
fn writers_refuse_read_only_targets_even_as_root() {
    use std::os::unix::fs::PermissionsExt;
    let dir = std::env::temp_dir().join(format!("talus_ro_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("locked.sto");
    std::fs::write(&file, "keep me").unwrap();
    std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o444)).unwrap();
    let t = talus_io::Table::new(vec!["a".into()]);
    let err = talus_io::write_sto(&file, &t).unwrap_err();
    assert!(err.to_string().contains("read-only"), "{err}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
    // A read-only folder: nothing is created in it.
    let sub = dir.join("ro");
    std::fs::create_dir_all(&sub).unwrap();
    std::fs::set_permissions(&sub, std::fs::Permissions::from_mode(0o555)).unwrap();
    assert!(talus_io::write_sto(sub.join("new.sto"), &t).is_err());
    assert!(std::fs::read_dir(&sub).unwrap().next().is_none());
    std::fs::set_permissions(&sub, std::fs::Permissions::from_mode(0o755)).unwrap();
    std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o644)).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn write_all_atomic_writes_every_file_or_none() {
    use std::os::unix::fs::PermissionsExt;
    let dir = std::env::temp_dir().join(format!("talus_write_all_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("ro")).unwrap();
    let (a, b) = (dir.join("a.txt"), dir.join("b.txt"));
    std::fs::write(&a, "old a").unwrap();
    talus_io::write_all_atomic(&[(a.as_path(), b"new a".as_slice()), (b.as_path(), b"new b")])
        .unwrap();
    assert_eq!(std::fs::read_to_string(&a).unwrap(), "new a");
    assert_eq!(std::fs::read_to_string(&b).unwrap(), "new b");
    // One target in a read-only folder: the error names it, nothing else changes, no
    // temporary file is left anywhere.
    let ro = dir.join("ro");
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    let c = ro.join("c.txt");
    let err = talus_io::write_all_atomic(&[
        (a.as_path(), b"newer a".as_slice()),
        (c.as_path(), b"c"),
        (b.as_path(), b"newer b"),
    ])
    .unwrap_err();
    assert!(err.to_string().contains("c.txt"), "{err}");
    assert_eq!(std::fs::read_to_string(&a).unwrap(), "new a");
    assert_eq!(std::fs::read_to_string(&b).unwrap(), "new b");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["a.txt", "b.txt", "ro"]);
    assert!(std::fs::read_dir(&ro).unwrap().next().is_none());
    // The same path twice is refused before anything is written.
    let err = talus_io::write_all_atomic(&[(a.as_path(), b"x".as_slice()), (a.as_path(), b"y")])
        .unwrap_err();
    assert!(err.to_string().contains("twice"), "{err}");
    assert_eq!(std::fs::read_to_string(&a).unwrap(), "new a");
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

/// The names in `dir`, sorted.
fn names_in(dir: &std::path::Path) -> Vec<String> {
    let mut names: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    names
}

/// `StoWriter` rows are the bytes `sto_to_string` renders for the whole table (the rendering
/// `write_sto` also streams); nothing is at the path before the commit; a writer that is
/// dropped, short of rows or given a row of the wrong width leaves nothing behind.
#[test]
fn sto_writer_streams_the_bytes_of_the_whole_table_or_nothing() {
    let dir = std::env::temp_dir().join(format!("talus_sto_writer_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut t = talus_io::Table::new(vec!["a".into(), "b".into(), "c".into()]);
    t.meta.name = "Streamed".into();
    t.meta.in_degrees = Some(false);
    t.meta.header.push(("units".into(), "m".into()));
    t.meta.comments.push("a comment".into());
    for r in 0..1000 {
        let x = r as f64 * 0.001;
        t.push_row(
            x,
            &[x.sin(), -1.5e-7 * x, if r == 7 { f64::NAN } else { 0.0 }],
        )
        .unwrap();
    }
    let want = talus_io::sto_to_string(&t);
    // write_sto streams the same bytes.
    let whole = dir.join("whole.sto");
    talus_io::write_sto(&whole, &t).unwrap();
    assert_eq!(std::fs::read_to_string(&whole).unwrap(), want);
    // Row by row, from a header table without rows.
    let mut header = t.clone();
    header.time.clear();
    header.data.clear();
    let path = dir.join("rows.sto");
    let mut w = talus_io::StoWriter::create(&path, &header, t.nrows()).unwrap();
    for r in 0..t.nrows() {
        w.push_row(t.time[r], t.row(r)).unwrap();
    }
    assert_eq!(w.rows(), 1000);
    let staged = w.finish().unwrap();
    assert!(!path.exists(), "nothing at the path before the commit");
    staged.commit().unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), want);
    assert_eq!(names_in(&dir), ["rows.sto", "whole.sto"]);
    // Dropped half way, short of rows, or a row of the wrong width: no file, no temporary.
    let other = dir.join("other.sto");
    let mut w = talus_io::StoWriter::create(&other, &header, 3).unwrap();
    w.push_row(0.0, &[1.0, 2.0, 3.0]).unwrap();
    drop(w);
    let mut w = talus_io::StoWriter::create(&other, &header, 3).unwrap();
    w.push_row(0.0, &[1.0, 2.0, 3.0]).unwrap();
    let err = w.finish().unwrap_err();
    assert!(err.to_string().contains("1 rows written of 3"), "{err}");
    let mut w = talus_io::StoWriter::create(&other, &header, 3).unwrap();
    let err = w.push_row(0.0, &[1.0, 2.0]).unwrap_err();
    assert!(err.to_string().contains("has 2 values"), "{err}");
    drop(w);
    assert_eq!(names_in(&dir), ["rows.sto", "whole.sto"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `commit_all` renames every staged file or none: a path given twice is refused and every
/// temporary file removed; files dropped uncommitted leave nothing.
#[test]
fn commit_all_renames_every_staged_file_or_none() {
    let dir = std::env::temp_dir().join(format!("talus_commit_all_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (a, b) = (dir.join("a.txt"), dir.join("b.txt"));
    std::fs::write(&a, "old a").unwrap();
    let stage = |p: &std::path::Path, text: &str| {
        let mut f = talus_io::StagedFile::create(p).unwrap();
        f.write_all(text.as_bytes()).unwrap();
        f
    };
    talus_io::commit_all(vec![stage(&a, "new a"), stage(&b, "new b")]).unwrap();
    assert_eq!(std::fs::read_to_string(&a).unwrap(), "new a");
    assert_eq!(std::fs::read_to_string(&b).unwrap(), "new b");
    let err =
        talus_io::commit_all(vec![stage(&a, "x"), stage(&b, "y"), stage(&a, "z")]).unwrap_err();
    assert!(err.to_string().contains("twice"), "{err}");
    assert_eq!(std::fs::read_to_string(&a).unwrap(), "new a");
    assert_eq!(std::fs::read_to_string(&b).unwrap(), "new b");
    drop(stage(&dir.join("c.txt"), "c"));
    assert_eq!(names_in(&dir), ["a.txt", "b.txt"]);
    let _ = std::fs::remove_dir_all(&dir);
}
