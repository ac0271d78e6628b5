//! `--case N|LABEL`: one case of a scenario, by its index (0-based, in the scenario's order) or
//! by its label (`"Kp=2 Ki=0.5"`), the same on every subcommand that takes one.

use std::fmt;

/// A case picked on the command line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CaseSel {
    /// By index, 0-based.
    Index(usize),
    /// By label, exactly as reports print it.
    Label(String),
}

impl CaseSel {
    /// `--case`'s parser: all digits is an index, anything else a label.
    pub fn parse(s: &str) -> Result<CaseSel, String> {
        let s = s.trim();
        if s.is_empty() {
            return Err("a case index (0, 1, …) or label (\"Kp=2 Ki=0.5\")".into());
        }
        if s.bytes().all(|b| b.is_ascii_digit()) {
            return s
                .parse()
                .map(CaseSel::Index)
                .map_err(|_| format!("{s} is too large for a case index"));
        }
        Ok(CaseSel::Label(s.to_string()))
    }

    /// The index of the case among `labels`, or an error listing every case with its index.
    pub fn resolve<S: AsRef<str>>(&self, labels: &[S]) -> Result<usize, String> {
        let found = match self {
            CaseSel::Index(i) => (*i < labels.len()).then_some(*i),
            CaseSel::Label(l) => labels.iter().position(|x| x.as_ref() == l),
        };
        found.ok_or_else(|| {
            let listed = list(labels);
            match self {
                CaseSel::Index(i) => format!(
                    "--case {i}: there are {} case(s), 0..={}: {listed}",
                    labels.len(),
                    labels.len().saturating_sub(1)
                ),
                CaseSel::Label(l) => format!("--case \"{l}\": no case has that label: {listed}"),
            }
        })
    }
}

/// `0 "Kp=1 Ki=0.2", 1 "Kp=2 Ki=0.2"`.
pub fn list<S: AsRef<str>>(labels: &[S]) -> String {
    labels
        .iter()
        .enumerate()
        .map(|(i, l)| format!("{i} \"{}\"", l.as_ref()))
        .collect::<Vec<_>>()
        .join(", ")
}

impl fmt::Display for CaseSel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CaseSel::Index(i) => write!(f, "{i}"),
            CaseSel::Label(l) => write!(f, "\"{l}\""),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digits_are_an_index_anything_else_a_label_and_misses_list_every_case() {
        let labels = ["Kp=1 Ki=0.2", "Kp=2 Ki=0.2", "7"];
        assert_eq!(CaseSel::parse("1"), Ok(CaseSel::Index(1)));
        assert_eq!(
            CaseSel::parse(" Kp=2 Ki=0.2 "),
            Ok(CaseSel::Label("Kp=2 Ki=0.2".into()))
        );
        assert!(CaseSel::parse("").is_err());
        assert!(CaseSel::parse("99999999999999999999999").is_err());
        assert_eq!(CaseSel::Index(1).resolve(&labels), Ok(1));
        assert_eq!(CaseSel::Label("Kp=2 Ki=0.2".into()).resolve(&labels), Ok(1));
        // A label that is all digits is reached as its index: "7" is case 7, not case 2.
        assert!(CaseSel::parse("7").is_ok_and(|c| c.resolve(&labels).is_err()));
        let e = CaseSel::Index(3)
            .resolve(&labels)
            .expect_err("out of range");
        assert_eq!(
            e,
            "--case 3: there are 3 case(s), 0..=2: 0 \"Kp=1 Ki=0.2\", 1 \"Kp=2 Ki=0.2\", 2 \"7\""
        );
        let e = CaseSel::Label("Kp=3".into())
            .resolve(&labels)
            .expect_err("no label");
        assert!(
            e.starts_with("--case \"Kp=3\": no case has that label: 0 \"Kp=1 Ki=0.2\""),
            "{e}"
        );
    }
}
