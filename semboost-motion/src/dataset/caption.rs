//! Caption lines of `texts/ID.txt`: `caption#word/POS word/POS ...#start#end` (start/end in
//! seconds; 0.0 and 0.0 = the whole clip), as read by the T2M `Text2MotionDatasetV2`.

use crate::limits::MAX_CAPTION_CHARS;

/// One caption of a clip.
#[derive(Debug, Clone, PartialEq)]
pub struct Caption {
    pub text: String,
    /// `word/POS` tokens.
    pub tokens: Vec<String>,
    /// Start of the captioned part in seconds (f64: the reference crops at `int(start * 20)` in
    /// float64, and f32 rounding could move a crop by a frame) (0.0 with `end` 0.0: the whole clip).
    pub start: f64,
    pub end: f64,
}

impl Caption {
    /// A caption covering the whole clip.
    pub fn whole(text: impl Into<String>, tokens: Vec<String>) -> Self {
        Self {
            text: text.into(),
            tokens,
            start: 0.0,
            end: 0.0,
        }
    }

    /// Whether the caption describes the whole clip (the reference's `f_tag == 0 and to_tag == 0`).
    pub fn is_whole_clip(&self) -> bool {
        self.start == 0.0 && self.end == 0.0
    }
}

/// Parses one line. NaN times count as 0.0, like the reference; infinite ones (which the
/// reference's `int(start * 20)` cannot crop at) and captions over
/// [`MAX_CAPTION_CHARS`] are errors.
pub fn parse_caption_line(line: &str) -> Result<Caption, String> {
    let parts: Vec<&str> = line.trim().split('#').collect();
    if parts.len() < 4 {
        return Err(format!(
            "expected 4 '#'-separated fields, found {}",
            parts.len()
        ));
    }
    let chars = parts[0].chars().count();
    if chars > MAX_CAPTION_CHARS {
        return Err(format!(
            "caption has {chars} characters; at most {MAX_CAPTION_CHARS} are accepted \
             (limits::MAX_CAPTION_CHARS)"
        ));
    }
    let time = |s: &str, what: &str| -> Result<f64, String> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| format!("{what} time {s:?} is not a number"))?;
        if v.is_infinite() {
            return Err(format!("{what} time {s:?} is infinite, expected seconds"));
        }
        Ok(if v.is_nan() { 0.0 } else { v })
    };
    Ok(Caption {
        text: parts[0].to_string(),
        tokens: parts[1].split(' ').map(str::to_string).collect(),
        start: time(parts[2], "start")?,
        end: time(parts[3], "end")?,
    })
}

/// Parses a whole caption file; blank lines are skipped. Errors carry the 1-based line number.
pub fn parse_captions(text: &str) -> Result<Vec<Caption>, (usize, String)> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| parse_caption_line(l).map_err(|e| (i + 1, e)))
        .collect()
}

/// Formats one caption as a line (without newline).
pub fn format_caption_line(caption: &Caption) -> String {
    format!(
        "{}#{}#{:?}#{:?}",
        caption.text,
        caption.tokens.join(" "),
        caption.start,
        caption.end
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_reference_line() {
        let c = parse_caption_line("a man walks.#a/DET man/NOUN walk/VERB#0.0#0.0\n").unwrap();
        assert_eq!(c.text, "a man walks.");
        assert_eq!(c.tokens, vec!["a/DET", "man/NOUN", "walk/VERB"]);
        assert!(c.is_whole_clip());
    }

    #[test]
    fn nan_times_are_zero() {
        let c = parse_caption_line("x#x/X#nan#nan").unwrap();
        assert!(c.is_whole_clip());
    }

    #[test]
    fn round_trips() {
        let c = Caption {
            text: "jump".into(),
            tokens: vec!["jump/VERB".into()],
            start: 1.5,
            end: 3.0,
        };
        assert_eq!(parse_caption_line(&format_caption_line(&c)).unwrap(), c);
    }

    #[test]
    fn infinite_times_and_overlong_captions_are_errors() {
        crate::assert_err!(parse_caption_line("x#x/X#inf#0"), Err(m) if m == "start time \"inf\" is infinite, expected seconds");
        crate::assert_err!(parse_caption_line("x#x/X#0#-infinity"), Err(m) if m == "end time \"-infinity\" is infinite, expected seconds");
        let long = format!("{}#w/X#0#0", "é".repeat(MAX_CAPTION_CHARS + 1));
        crate::assert_err!(parse_caption_line(&long), Err(m) if m.starts_with("caption has 10001 characters; at most 10000"));
        let longest = format!("{}#w/X#0#0", "é".repeat(MAX_CAPTION_CHARS));
        assert_eq!(
            parse_caption_line(&longest).unwrap().text.chars().count(),
            MAX_CAPTION_CHARS
        );
    }

    #[test]
    fn short_line_is_an_error() {
        crate::assert_err!(parse_caption_line("only#two"), Err(m) if m.contains("expected 4 '#'-separated fields, found 2"));
        assert_eq!(parse_captions("a#b#0#0\nbad").unwrap_err().0, 2);
    }
}
