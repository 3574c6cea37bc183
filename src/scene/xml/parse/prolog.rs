//! What pugixml (Mitsuba 3's XML reader) skips outside the root element,
//! made invisible to roxmltree without moving a line or a column.
//!
//! Mitsuba 3 reads a scene with pugixml's default mode (`parse_cdata |
//! parse_escapes | parse_wconv_attribute | parse_eol`: no comments,
//! processing instructions, declarations or DOCTYPE are kept). At the
//! document level, outside the root element, pugixml then skips every run of
//! character data up to the next `<` (whatever it holds, `>` and `&`
//! included), every comment (a `--` inside it included), every processing
//! instruction and XML declaration (the latter wherever it stands, inside
//! elements too, and however many), `<!DOCTYPE ...>` with its internal
//! subset, and CDATA sections; it still refuses a `<` that opens no markup
//! (`a < b`), an end tag, an unterminated comment, PI or CDATA, a `<?`
//! without a target name and a file without any element ("No document
//! element found"). roxmltree follows XML 1.0 and refuses all of the
//! skipped forms but a well-formed comment, PI and a leading declaration
//! (and its DTD support is off). [`pugixml_prolog`] walks the document level
//! token by token as pugixml does and blanks what it skips and roxmltree
//! would refuse (spaces; newlines kept, one space per character), so every
//! error elsewhere keeps its line and column, and what pugixml refuses is
//! left in place for roxmltree to refuse at its position. Text *inside*
//! elements is not touched (a dropped `<` turns a parameter into text,
//! which Mitsuba would ignore silently: the parser reports it at its line).
//!
//! Still refused although Mitsuba 3.9.1 loads them: a second element after
//! the root (pugixml keeps it, Mitsuba reads only the first; two roots are
//! taken as two files run together), and a NUL byte, which ends the file for
//! pugixml (`scene_text` in `scene/xml/mod.rs` refuses it first).

use std::borrow::Cow;

/// `text` with what pugixml skips and roxmltree would refuse replaced by
/// spaces (newlines kept, one space per character; module notes): outside
/// the root element, character data other than whitespace, CDATA sections,
/// `<!DOCTYPE ...>` and processing instructions; anywhere, comments that
/// roxmltree refuses (holding `--`) and every XML declaration but a
/// well-formed one opening the file. Unchanged (borrowed) when there is
/// none. The walk stops, blanking nothing further, at the first thing
/// pugixml refuses (and at a second root element), so that roxmltree
/// refuses it where it stands.
pub(crate) fn pugixml_prolog(text: &str) -> Cow<'_, str> {
    let b = text.as_bytes();
    let mut blank: Vec<(usize, usize)> = Vec::new();
    let start = if text.starts_with('\u{feff}') { 3 } else { 0 };
    let (mut i, mut rooted) = (start, false);
    while i < b.len() {
        if b[i] != b'<' {
            // Character data: pugixml skips it up to the next '<'.
            let end = find(b, i, b"<").unwrap_or(b.len());
            if !b[i..end].iter().all(|&c| is_space(c)) {
                blank.push((i, end));
            }
            i = end;
            continue;
        }
        let end = match markup(b, i) {
            Some(Markup::Element) if !rooted => {
                rooted = true;
                match root_end(text, i, &mut blank) {
                    Some(end) => end,
                    None => break,
                }
            }
            Some(Markup::Skipped(end, kind)) => {
                let keep = match kind {
                    Kind::Declaration => i == start && roxmltree_reads(&text[i..end]),
                    Kind::Comment => roxmltree_reads(&text[i..end]),
                    Kind::Pi | Kind::Cdata | Kind::Doctype => false,
                };
                if !keep {
                    blank.push((i, end));
                }
                end
            }
            // A second root element, or what pugixml refuses.
            _ => break,
        };
        i = end;
    }
    if blank.is_empty() {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len());
    let mut at = 0;
    for (a, e) in blank {
        out.push_str(&text[at..a]);
        out.extend(text[a..e].chars().map(|c| match c {
            '\n' | '\r' => c,
            _ => ' ',
        }));
        at = e;
    }
    out.push_str(&text[at..]);
    Cow::Owned(out)
}

/// The markup kinds pugixml (default mode) reads and drops.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Declaration,
    Pi,
    Comment,
    Cdata,
    Doctype,
}

/// What a `<` opens at the document level.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Markup {
    /// A start tag.
    Element,
    /// Markup pugixml skips, ending (exclusive) at the byte given.
    Skipped(usize, Kind),
}

/// The markup opening at `b[i] == b'<'` as pugixml reads it at the document
/// level; None where pugixml refuses it (an end tag, `<` then a space, an
/// unterminated comment, PI, CDATA or DOCTYPE).
fn markup(b: &[u8], i: usize) -> Option<Markup> {
    let rest = &b[i..];
    let skipped = |end, kind| Some(Markup::Skipped(end, kind));
    if rest.starts_with(b"<!--") {
        skipped(find(b, i + 4, b"-->")? + 3, Kind::Comment)
    } else if rest.starts_with(b"<![CDATA[") {
        skipped(find(b, i + 9, b"]]>")? + 3, Kind::Cdata)
    } else if rest.starts_with(b"<!DOCTYPE") {
        skipped(doctype_end(b, i)?, Kind::Doctype)
    } else if rest.starts_with(b"<?") {
        let (end, declaration) = pi_end(b, i)?;
        let kind = if declaration {
            Kind::Declaration
        } else {
            Kind::Pi
        };
        skipped(end, kind)
    } else if rest.get(1).is_some_and(|&c| is_start_symbol(c)) {
        Some(Markup::Element)
    } else {
        None
    }
}

/// The end of the element whose start tag opens at `text[i]` (after its end
/// tag), with the declarations and the comments roxmltree refuses inside it
/// pushed on `blank`; None if it does not end or holds what pugixml refuses.
/// Character data in it is not read (only its `<`s).
fn root_end(text: &str, i: usize, blank: &mut Vec<(usize, usize)>) -> Option<usize> {
    let b = text.as_bytes();
    let (mut s, mut depth) = (i, 0usize);
    loop {
        s = find(b, s, b"<")?;
        let rest = &b[s..];
        if rest.starts_with(b"<!--") {
            let end = find(b, s + 4, b"-->")? + 3;
            if !roxmltree_reads(&text[s..end]) {
                blank.push((s, end));
            }
            s = end;
        } else if rest.starts_with(b"<![CDATA[") {
            s = find(b, s + 9, b"]]>")? + 3;
        } else if rest.starts_with(b"<?") {
            let (end, declaration) = pi_end(b, s)?;
            if declaration {
                blank.push((s, end));
            }
            s = end;
        } else if rest.starts_with(b"</") {
            // An end tag holds no quote and no '>' before its own.
            s = find(b, s + 2, b">")? + 1;
            depth = depth.checked_sub(1)?;
            if depth == 0 {
                return Some(s);
            }
        } else if rest.get(1).is_some_and(|&c| is_start_symbol(c)) {
            // A start tag: '>' and '/' inside quoted values do not end it.
            s += 1;
            loop {
                match *b.get(s)? {
                    q @ (b'"' | b'\'') => s = find(b, s + 1, &[q])? + 1,
                    b'>' => break,
                    b'<' => return None,
                    _ => s += 1,
                }
            }
            s += 1;
            if b[s - 2] != b'/' {
                depth += 1;
            } else if depth == 0 {
                return Some(s);
            }
        } else {
            return None;
        }
    }
}

/// The end of the processing instruction opening at `b[i..]` (`<?`) and
/// whether it is an XML declaration (its target `xml` in any case, as
/// pugixml tells them); None without a target name or a closing `?>`.
fn pi_end(b: &[u8], i: usize) -> Option<(usize, bool)> {
    let t = i + 2;
    if !is_start_symbol(*b.get(t)?) {
        return None;
    }
    let mut s = t + 1;
    while b.get(s).is_some_and(|&c| is_symbol(c)) {
        s += 1;
    }
    let declaration = b[t..s].eq_ignore_ascii_case(b"xml");
    Some((find(b, s, b"?>")? + 2, declaration))
}

/// The end of `<!DOCTYPE ...>` opening at `b[i]`, read as pugixml's
/// `parse_doctype_group` does: `<!...>` groups nest, quoted strings,
/// `<?...?>`, comments and `<![...]]>` sections are skipped whole (so their
/// `>` do not end it); None where pugixml refuses it.
fn doctype_end(b: &[u8], i: usize) -> Option<usize> {
    let (mut s, mut depth) = (i + 2, 0usize);
    while s < b.len() {
        let rest = &b[s..];
        if rest.starts_with(b"<![") {
            s = ignore_end(b, s)?;
        } else if rest.starts_with(b"<!") && rest.get(2) != Some(&b'-') {
            s += 2;
            depth += 1;
        } else if rest.starts_with(b"<?") {
            s = find(b, s + 2, b"?>")? + 2;
        } else if rest.starts_with(b"<!--") {
            s = find(b, s + 4, b"-->")? + 3;
        } else if let q @ (b'"' | b'\'') = b[s] {
            s = find(b, s + 1, &[q])? + 1;
        } else if b[s] == b'<' {
            return None;
        } else if b[s] == b'>' {
            if depth == 0 {
                return Some(s + 1);
            }
            depth -= 1;
            s += 1;
        } else {
            s += 1;
        }
    }
    None
}

/// The end of a (nested) `<![ ... ]]>` section opening at `b[i]`.
fn ignore_end(b: &[u8], i: usize) -> Option<usize> {
    let (mut s, mut depth) = (i + 3, 0usize);
    while s < b.len() {
        if b[s..].starts_with(b"<![") {
            s += 3;
            depth += 1;
        } else if b[s..].starts_with(b"]]>") {
            s += 3;
            if depth == 0 {
                return Some(s);
            }
            depth -= 1;
        } else {
            s += 1;
        }
    }
    None
}

/// Whether roxmltree reads `markup` (a comment or a declaration) before an
/// element: the forms pugixml skips are kept only then.
fn roxmltree_reads(markup: &str) -> bool {
    roxmltree::Document::parse(&format!("{markup}<a/>")).is_ok()
}

/// The first `pat` in `b` at or after `from`.
fn find(b: &[u8], from: usize, pat: &[u8]) -> Option<usize> {
    let hay = b.get(from..)?;
    hay.windows(pat.len())
        .position(|w| w == pat)
        .map(|p| from + p)
}

/// pugixml's `ct_space`.
fn is_space(c: u8) -> bool {
    matches!(c, b' ' | b'\t' | b'\n' | b'\r')
}

/// pugixml's `ct_start_symbol`: a letter, `_`, `:` or any non-ASCII byte.
fn is_start_symbol(c: u8) -> bool {
    c.is_ascii_alphabetic() || c == b'_' || c == b':' || c >= 0x80
}

/// pugixml's `ct_symbol`: a start symbol, a digit, `-` or `.`.
fn is_symbol(c: u8) -> bool {
    is_start_symbol(c) || c.is_ascii_digit() || c == b'-' || c == b'.'
}

/// roxmltree's error on the (blanked) `text` as line, column and message;
/// a file without any element is placed at its end and said so, as Mitsuba
/// does ("No document element found").
pub(crate) fn malformed(text: &str, e: &roxmltree::Error) -> (u32, u32, String) {
    if let roxmltree::Error::NoRootNode = e {
        let line = text.matches('\n').count() + 1;
        let col = text.rsplit('\n').next().unwrap_or("").chars().count() + 1;
        let clamp = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
        return (
            clamp(line),
            clamp(col),
            "malformed XML: no element (only whitespace, comments, declarations or text outside any element); expected a root element such as <scene version=\"3.0.0\">".into(),
        );
    }
    let pos = e.pos();
    (pos.row, pos.col, format!("malformed XML: {e}"))
}

#[cfg(test)]
mod tests {
    use super::pugixml_prolog;
    use std::borrow::Cow;

    fn parses(text: &str) -> bool {
        roxmltree::Document::parse(&pugixml_prolog(text)).is_ok()
    }

    /// Lines and columns (in characters) kept: the same characters count,
    /// newlines where they were.
    fn positions_kept(text: &str, fixed: &str) {
        let nl = |s: &str| {
            s.chars()
                .enumerate()
                .filter(|&(_, c)| c == '\n' || c == '\r')
                .collect::<Vec<_>>()
        };
        assert_eq!(fixed.chars().count(), text.chars().count(), "{text:?}");
        assert_eq!(nl(fixed), nl(text), "{text:?}");
    }

    const ROOT: &str = "<scene version=\"3.0.0\"><shape type=\"sphere\"/></scene>";

    #[test]
    fn what_pugixml_skips_is_blanked_in_place() {
        let root = ROOT;
        for text in [
            format!("512<?xml version=\"1.0\"?>\n{root}\n"),
            format!("\n  <?xml version=\"1.0\" encoding=\"utf-8\"?>\n{root}\n"),
            format!("junk\n{root}"),
            format!("{root}\nxyz\n"),
            format!("\u{feff}512<?xml version='1.0'?>{root}"),
            format!("<?xml version=\"1.0\"?>\nstray é\n{root}"),
            format!("<!-- a -->\nstray\n<!-- b -->{root}"),
            format!("<![CDATA[ <x> ]]>{root}<![CDATA[]]>"),
            format!("<!-- a -->\n<?xml version=\"1.0\"?>{root}"),
            format!("<?xml version=\"1.0\"?><?xml version=\"1.0\"?>{root}"),
            format!("{root}\n a > b > c"),
            format!("<!-- a -- b -->{root}<!-- c --->"),
            format!("<!DOCTYPE scene [ <!ENTITY e \"a>b\"> <!-- > --> <?p > ?> <![ x [ > ]]> ]>\n{root}"),
            "<scene version=\"3.0.0\"><?xml version=\"1.0\"?><!--a--b--><shape type=\"sphere\"/></scene>".to_string(),
        ] {
            assert!(roxmltree::Document::parse(&text).is_err(), "{text:?}");
            let fixed = pugixml_prolog(&text);
            assert!(parses(&text), "{text:?} -> {fixed:?}");
            positions_kept(&text, &fixed);
        }
        // Processing instructions outside the root are blanked although
        // roxmltree reads them: pugixml drops them all the same.
        let text = format!("<?xml-stylesheet href=\"a>b\"?>{root}<?pi?>");
        let fixed = pugixml_prolog(&text);
        assert_eq!(fixed.trim(), root, "{text:?}");
        positions_kept(&text, &fixed);
    }

    #[test]
    fn well_formed_files_and_text_inside_elements_are_untouched() {
        for text in [
            "<?xml version=\"1.0\"?>\n<scene version=\"3.0.0\"/>\n",
            "\u{feff}<?xml version=\"1.0\"?>\n<scene version=\"3.0.0\"/>\n",
            "\n<scene version=\"3.0.0\"/>",
            "<!-- a < b -->\n<scene version=\"3.0.0\">text &amp; > </scene>\n<!-- c -->",
            "<scene a=\"x>y/\" b='\"'><![CDATA[</scene>]]><!-- </scene> --></scene>",
            "<scene version=\"3.0.0\"/><scene/>",
            "",
        ] {
            assert!(matches!(pugixml_prolog(text), Cow::Borrowed(_)), "{text:?}");
        }
        // What pugixml refuses stays for roxmltree to refuse: a truncated
        // root, a second root, '<' then a space, an end tag at the top.
        for text in [
            "<scene version=\"3.0.0\"><shape type=\"sphere\"/>",
            "<scene version=\"3.0.0\"/>\n<scene/>",
            "<scene version=\"3.0.0\"/>\nx < y",
            "<scene version=\"3.0.0\"/>\n</scene>",
            "<scene version=\"3.0.0\"/>\n<!-- open",
            "<? xml?><scene version=\"3.0.0\"/>",
        ] {
            assert!(!parses(text), "{text:?}");
        }
    }

    /// The root's end as the walk reads it is roxmltree's on every
    /// well-formed scene of the test suite (so nothing inside a root is
    /// taken for the document level).
    #[test]
    fn the_root_ends_where_roxmltree_ends_it() {
        let mut stack = vec![std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests")];
        let mut n = 0;
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                    continue;
                }
                let Ok(text) = std::fs::read_to_string(&p) else {
                    continue;
                };
                let Ok(doc) = roxmltree::Document::parse(&text) else {
                    continue;
                };
                if p.extension().is_none_or(|e| e != "xml") {
                    continue;
                }
                let r = doc.root_element().range();
                let mut blank = Vec::new();
                assert_eq!(
                    super::root_end(&text, r.start, &mut blank),
                    Some(r.end),
                    "{p:?}"
                );
                assert!(blank.is_empty(), "{p:?}");
                assert!(matches!(pugixml_prolog(&text), Cow::Borrowed(_)), "{p:?}");
                n += 1;
            }
        }
        assert!(n >= 20, "only {n} scene files read");
    }

    /// Random mutations of valid files (fragments of every kind of markup
    /// inserted, ranges cut and doubled; a fixed seed, 3000 of them): no
    /// panic, positions kept, the output read again unchanged, and a file
    /// roxmltree reads keeps its root element's bytes and still parses.
    #[test]
    fn random_mutations_never_panic_and_keep_positions() {
        const FRAGMENTS: [&str; 28] = [
            "<",
            ">",
            "\n",
            " ",
            "x",
            "é",
            "&",
            "\"",
            "'",
            "/",
            "?",
            "!",
            "-",
            "[",
            "]",
            "<!--",
            "-->",
            "<?xml version=\"1.0\"?>",
            "<?",
            "?>",
            "<![CDATA[",
            "]]>",
            "<!DOCTYPE s [",
            "<!ENTITY e 'a'>",
            "<a/>",
            "</a>",
            "<a b=\"c\">",
            "\u{feff}",
        ];
        let bases = [
            format!("<?xml version=\"1.0\"?>\n<!-- c -->\n{ROOT}\n"),
            format!("<!DOCTYPE s [<!ENTITY e \"x\">]>\n{ROOT}<![CDATA[a]]>"),
            "<scene version=\"3.0.0\">\n<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.5\"/></bsdf>\n<!-- a --></scene>".to_string(),
        ];
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = |n: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n.max(1) as u64) as usize
        };
        for _ in 0..3000 {
            let mut text = bases[next(bases.len())].clone();
            for _ in 0..1 + next(4) {
                let cut =
                    |t: &str, k: usize| (k..=t.len()).find(|&k| t.is_char_boundary(k)).unwrap();
                let a = cut(&text, next(text.len() + 1));
                match next(3) {
                    0 => text.insert_str(a, FRAGMENTS[next(FRAGMENTS.len())]),
                    1 => {
                        let b = cut(&text, (a + next(8)).min(text.len()));
                        text.replace_range(a..b, "");
                    }
                    _ => {
                        let b = cut(&text, (a + next(12)).min(text.len()));
                        let part = text[a..b].to_string();
                        text.insert_str(b, &part);
                    }
                }
            }
            let fixed = pugixml_prolog(&text);
            positions_kept(&text, &fixed);
            assert_eq!(pugixml_prolog(&fixed), fixed, "not a fixed point: {text:?}");
            if let Ok(doc) = roxmltree::Document::parse(&text) {
                let r = doc.root_element().range();
                let again = roxmltree::Document::parse(&fixed);
                let again = again.unwrap_or_else(|e| panic!("{text:?} -> {fixed:?}: {e}"));
                let root = &fixed[again.root_element().range()];
                assert_eq!(root, &text[r], "{text:?}");
            }
        }
    }
}
