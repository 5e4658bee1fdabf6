//! Names: "did you mean", the name nearest a mistyped one, for error
//! messages that would otherwise only list what exists; and which names
//! robocal's outputs can carry.

/// Edit distance (insertions, deletions, substitutions) between `a` and
/// `b`, compared case-insensitively, character by character.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.to_lowercase().chars().collect();
    let b: Vec<char> = b.to_lowercase().chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let substitution = diagonal + usize::from(ca != cb);
            diagonal = row[j + 1];
            row[j + 1] = substitution.min(row[j] + 1).min(row[j + 1] + 1);
        }
    }
    row[b.len()]
}

/// The candidate nearest `name`, if one is near enough to be a typo: within
/// a third of the name's length in edits (at least 1, at most 4), the
/// first of the nearest in the candidates' order.
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let limit = (name.chars().count() / 3).clamp(1, 4);
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let d = edit_distance(name, c);
        if d <= limit && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

/// Why a link or joint name cannot go into the files robocal writes, if it
/// cannot: every CSV reader drops a cell's surrounding spaces and takes a
/// line beginning with `#` for a comment, and no line-based format carries
/// a control character (a tab, a line break). Any other name (commas,
/// quotes, `;`, YAML's `:` `{` `&` `*`, any Unicode) is written quoted where
/// a format needs it and reads back exactly.
pub fn unwritable(name: &str) -> Option<&'static str> {
    if name.chars().any(char::is_control) {
        Some("holds a control character (a tab or a line break), which the CSV and YAML files robocal writes cannot carry")
    } else if name.trim() != name {
        Some("begins or ends with white space, which CSV readers drop")
    } else if name.starts_with('#') {
        Some("begins with '#', which CSV readers take for a comment")
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_are_the_textbook_ones() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("flange", "flange"), 0);
        assert_eq!(edit_distance("Tool0", "tool0"), 0);
    }

    #[test]
    fn a_typo_finds_its_name_and_a_stranger_finds_none() {
        let links = [
            "base_link",
            "shoulder_link",
            "wrist_3_link",
            "tool0",
            "flange",
        ];
        assert_eq!(did_you_mean("wrist3_link", links), Some("wrist_3_link"));
        assert_eq!(did_you_mean("tool_0", links), Some("tool0"));
        assert_eq!(did_you_mean("Flange", links), Some("flange"));
        assert_eq!(did_you_mean("gripper", links), None);
    }

    #[test]
    fn names_that_no_output_carries_are_named() {
        for bad in ["a\tb", "a\nb", " a", "a ", "#a", "a\u{7}"] {
            assert!(unwritable(bad).is_some(), "{bad:?}");
        }
        for good in [
            "a,b",
            "a\"b",
            "a#b",
            "é 日本",
            "a: {b}",
            "&x",
            "*y",
            "a;b|c",
        ] {
            assert_eq!(unwritable(good), None, "{good:?}");
        }
    }
}
