//! The real hands the repository carries in `examples/hands` (their XML and licences, of their
//! meshes only the Shadow's collision meshes; `$HANDPLAN_REAL_HANDS` names another copy, such as
//! `scripts/fetch-real-hands`' with all the meshes): the Menagerie's Shadow hand, the LEAP hand and the Wonik Allegro hand. Shared by the
//! tests of `handplan` and `handplan-sim`.

use std::path::{Path, PathBuf};

/// The file `relative` of the fetched hands; panics, saying how to fetch them, when it is missing.
pub fn real_hand(relative: &str) -> PathBuf {
    let root = std::env::var_os("HANDPLAN_REAL_HANDS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/hands"));
    let path = root.join(relative);
    assert!(
        path.exists(),
        "{} is missing: the repository's examples/hands has it (or set HANDPLAN_REAL_HANDS)",
        path.display()
    );
    path
}
