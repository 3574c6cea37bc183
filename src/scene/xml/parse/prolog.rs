//! What pugixml (Mitsuba 3's XML reader) skips outside the root element,
//! made invisible to roxmltree without moving a line or a column.
//!
//! pugixml, in the document mode Mitsuba uses, drops character data at the
//! document level and reads an XML declaration wherever it stands. So files
//! that Mitsuba 3 loads may begin with stray bytes before `<?xml` (two of
//! NPPM's public 0.6 box scenes begin with `512<?xml`), with a blank line
//! before the declaration, or end with text after `</scene>`. roxmltree
//! follows the XML 1.0 rules and refuses all three. [`pugixml_prolog`]
//! blanks exactly those bytes (spaces; newlines kept), so every error
//! elsewhere in the file keeps its line and column. Text *inside* elements
//! is not touched: the parser reports it at its line (a dropped `<` turns a
//! parameter into text, which Mitsuba would ignore silently).

use std::borrow::Cow;

/// `text` with document-level character data before the first and after
/// the last markup, and an XML declaration that follows such data or
/// blank lines, replaced by spaces (newlines kept). Unchanged (borrowed)
/// when the file has none of them. Not blanked, so still refused with
/// their line (Mitsuba 3.9.1 loads them): text between two markups outside
/// the root (after the declaration, after a comment), a declaration after
/// a comment or a second one, CDATA outside the root, and trailing text
/// holding a `>`.
pub(crate) fn pugixml_prolog(text: &str) -> Cow<'_, str> {
    let body = text.strip_prefix('\u{feff}').unwrap_or(text);
    let bom = text.len() - body.len();
    let Some(first) = body.find('<') else {
        return Cow::Borrowed(text);
    };
    let mut blank: Vec<(usize, usize)> = Vec::new();
    if first > 0 {
        let lead = &body[..first];
        let declaration_follows = body[first..].starts_with("<?xml")
            && body[first + 5..].starts_with(|c: char| c.is_ascii_whitespace() || c == '?');
        if !lead.trim().is_empty() || declaration_follows {
            blank.push((bom, bom + first));
        }
        if declaration_follows {
            // `?>` ends the declaration (its attributes cannot hold one).
            if let Some(end) = body[first..].find("?>") {
                blank.push((bom + first, bom + first + end + 2));
            }
        }
    }
    if let Some(last) = body.rfind('>') {
        let tail = &body[last + 1..];
        if !tail.trim().is_empty() && !tail.contains('<') {
            blank.push((bom + last + 1, text.len()));
        }
    }
    if blank.is_empty() {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len());
    let mut at = 0;
    for (a, b) in blank {
        out.push_str(&text[at..a]);
        out.extend(
            text[a..b]
                .chars()
                .map(|c| if c == '\n' || c == '\r' { c } else { ' ' }),
        );
        at = b;
    }
    out.push_str(&text[at..]);
    Cow::Owned(out)
}

#[cfg(test)]
mod tests {
    use super::pugixml_prolog;

    fn parses(text: &str) -> bool {
        roxmltree::Document::parse(&pugixml_prolog(text)).is_ok()
    }

    #[test]
    fn what_pugixml_skips_is_blanked_in_place() {
        let root = "<scene version=\"3.0.0\"><shape type=\"sphere\"/></scene>";
        for text in [
            format!("512<?xml version=\"1.0\"?>\n{root}\n"),
            format!("\n  <?xml version=\"1.0\" encoding=\"utf-8\"?>\n{root}\n"),
            format!("junk\n{root}"),
            format!("{root}\nxyz\n"),
            format!("\u{feff}512<?xml version='1.0'?>{root}"),
        ] {
            assert!(roxmltree::Document::parse(&text).is_err(), "{text:?}");
            let fixed = pugixml_prolog(&text);
            assert!(parses(&text), "{text:?} -> {fixed:?}");
            // Same length, same newlines where they were: positions kept.
            assert_eq!(fixed.len(), text.len());
            let nl = |s: &str| s.match_indices('\n').map(|(i, _)| i).collect::<Vec<_>>();
            assert_eq!(nl(&fixed), nl(&text));
        }
    }

    #[test]
    fn well_formed_files_and_text_inside_elements_are_untouched() {
        for text in [
            "<?xml version=\"1.0\"?>\n<scene version=\"3.0.0\"/>\n",
            "\n<scene version=\"3.0.0\"/>",
            "<!-- a -->\n<scene version=\"3.0.0\">text</scene>",
            "<scene version=\"3.0.0\"/><scene/>",
            "no markup at all",
            "",
        ] {
            assert!(
                matches!(pugixml_prolog(text), std::borrow::Cow::Borrowed(_)),
                "{text:?}"
            );
        }
        // A truncated file stays refused (nothing after its last '>' is text
        // alone), and so does a second root element.
        assert!(!parses("<scene version=\"3.0.0\"><shape type=\"sphere\"/>"));
        assert!(!parses("<scene version=\"3.0.0\"/>\n<scene/>"));
    }
}
