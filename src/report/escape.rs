//! Showing input-derived text (file names, quoted log lines, reasons) as
//! text: in Markdown, in HTML and on a terminal.
//!
//! A log line or a file name is data, not markup: `<img onerror=…>` in a
//! quoted reply, `![x](/etc/…)` after a newline in a path, or an ESC
//! sequence in a file name must reach the reader as the characters they
//! are, never as an image, a script or a terminal command.

/// `s` as Markdown that renders as exactly its characters (CommonMark
/// §2.4: any ASCII punctuation may be backslash-escaped; parentheses need
/// none once brackets are escaped, so they stay readable). Line ends and
/// other control characters become visible escapes (`\n`), so an input
/// can never start a new Markdown block.
///
/// ```
/// use rangefit::report::escape::markdown;
/// assert_eq!(markdown("a*b*"), r"a\*b\*");
/// assert_eq!(markdown("x\n![i](y.svg)"), r"x\\n\!\[i\](y.svg)");
/// ```
pub fn markdown(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 8);
    // At the start of a list item a leading `-`, `+`, `=` or `1.` would
    // open a nested block.
    let lead_digits = s.bytes().take_while(u8::is_ascii_digit).count();
    let mut chars = s.chars().peekable();
    if let Some(&c) = chars.peek() {
        if matches!(c, '-' | '+' | '=') {
            out.push('\\');
        } else if lead_digits > 0 && matches!(s.as_bytes().get(lead_digits), Some(b'.' | b')')) {
            out.push_str(&s[..lead_digits]);
            out.push('\\');
            for _ in 0..lead_digits {
                chars.next();
            }
        }
    }
    for c in chars {
        match c {
            '\\' | '`' | '*' | '_' | '[' | ']' | '<' | '>' | '&' | '!' | '|' | '#' | '~' | '$' => {
                out.push('\\');
                out.push(c);
            }
            c if is_unsafe_char(c) => {
                // Shown as `\u{..}`; its backslash escaped for Markdown.
                for e in c.escape_default() {
                    if e == '\\' {
                        out.push('\\');
                    }
                    out.push(e);
                }
            }
            c => out.push(c),
        }
    }
    out
}

/// `s` as HTML text (element content or a quoted attribute value).
///
/// ```
/// assert_eq!(rangefit::report::escape::html("<a href=\"x\">&"), "&lt;a href=&quot;x&quot;&gt;&amp;");
/// ```
pub fn html(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// Control characters (C0, DEL, C1) and the Unicode direction overrides,
/// which can drive a terminal or reorder what a reader sees.
fn is_unsafe_char(c: char) -> bool {
    c.is_control() || matches!(c, '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}')
}

/// A path or a name for a terminal: every control character (line ends
/// too) shown escaped (`\u{1b}`), so a file name cannot move the cursor,
/// recolour or retitle the user's terminal.
///
/// ```
/// assert_eq!(rangefit::report::escape::terminal("a\u{1b}[2Jb\n"), "a\\u{1b}[2Jb\\n");
/// ```
pub fn terminal(s: &str) -> String {
    if !s.chars().any(is_unsafe_char) {
        return s.to_string();
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        if is_unsafe_char(c) {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// A whole message for a terminal: as [`terminal`], but the message's own
/// line ends and tabs kept, so multi-line errors stay readable.
pub fn terminal_message(s: &str) -> String {
    s.split('\n')
        .map(|l| l.split('\t').map(terminal).collect::<Vec<_>>().join("\t"))
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_escapes_render_as_the_original_text() {
        use pulldown_cmark::{Event, Options, Parser};
        for s in [
            "<img src=x onerror=alert(1)>",
            "![t](http://evil/x.png)",
            "a `b` **c** _d_ [e](f) | g | # h ~~i~~ &amp; \\",
            "line\n![fig](track.svg)\n- item",
            "\u{1b}[31mred",
            "- not a list",
            "12. not a list either",
            "+ or this",
        ] {
            let md = format!("x {} y", markdown(s));
            let mut text = String::new();
            for e in Parser::new_ext(&md, Options::ENABLE_TABLES | Options::ENABLE_STRIKETHROUGH) {
                match e {
                    Event::Text(t) => text.push_str(&t),
                    Event::Start(_) | Event::End(_) => {}
                    other => panic!("{s:?} gave {other:?}"),
                }
            }
            let expected = format!("x {} y", terminal(s));
            assert_eq!(text, expected, "{s:?}");
        }
    }

    #[test]
    fn terminal_escapes_controls_only() {
        assert_eq!(terminal("plain ü/α"), "plain ü/α");
        assert_eq!(terminal("\u{202E}fdp.exe"), "\\u{202e}fdp.exe");
        assert_eq!(terminal_message("a\n\tb\u{7}"), "a\n\tb\\u{7}");
    }
}
