//! "Did you mean": the closest of the accepted names to a misspelt one.
//!
//! ```
//! use hilbench_core::suggest::did_you_mean;
//! let known = ["load_overload", "cable_slack"];
//! assert_eq!(did_you_mean("load_overlaod", known), " (did you mean \"load_overload\"?)");
//! assert_eq!(did_you_mean("zzz", known), "");
//! ```

/// Levenshtein distance between `a` and `b`, in characters.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// ` (did you mean "NAME"?)` for the accepted name closest to `name`, within 3 edits; empty
/// when none is that close.
pub fn did_you_mean<'a>(name: &str, known: impl IntoIterator<Item = &'a str>) -> String {
    known
        .into_iter()
        .map(|k| (edit_distance(k, name), k))
        .filter(|(d, _)| *d <= 3)
        .min_by_key(|(d, _)| *d)
        .map_or(String::new(), |(_, k)| format!(" (did you mean \"{k}\"?)"))
}
