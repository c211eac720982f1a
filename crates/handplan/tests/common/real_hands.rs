//! The real hands `scripts/fetch-real-hands` puts in `target/real-hands` (or
//! `$HANDPLAN_REAL_HANDS`): the Menagerie's Shadow hand, the LEAP hand and the Wonik Allegro hand,
//! which the repository does not carry. Shared by the tests of `handplan` and `handplan-sim`.

use std::path::{Path, PathBuf};

/// The file `relative` of the fetched hands; panics, saying how to fetch them, when it is missing.
pub fn real_hand(relative: &str) -> PathBuf {
    let root = std::env::var_os("HANDPLAN_REAL_HANDS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/real-hands"));
    let path = root.join(relative);
    assert!(
        path.exists(),
        "{} is missing: run `bash scripts/fetch-real-hands` (or set HANDPLAN_REAL_HANDS)",
        path.display()
    );
    path
}
