//! The fuzz corpus (`fuzz/corpus/<target>/`, minimised by `cargo fuzz cmin`) replayed on
//! the stable toolchain through the fuzz targets' own entry points: every input must
//! return without a panic (a panic fails this test and names the input).

use std::path::Path;

fn replay(target: &str, run: fn(&[u8])) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(target);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(
        files.len() >= 3,
        "{}: only {} inputs",
        dir.display(),
        files.len()
    );
    for f in &files {
        let data = std::fs::read(f).unwrap();
        let caught = std::panic::catch_unwind(|| run(&data));
        assert!(caught.is_ok(), "{} panicked", f.display());
    }
}

#[test]
fn fuzz_corpus_stl_doctor_replays_without_panics() {
    replay("stl_doctor", thermogran::fuzz_entry::stl_doctor);
}

#[test]
fn fuzz_corpus_case_validate_replays_without_panics() {
    replay("case_validate", thermogran::fuzz_entry::case_validate);
}
