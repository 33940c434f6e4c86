//! Text quoted from an input into an error, a summary or metadata is bounded: a prefix and
//! the length, never something as long as the input itself (a 300-MB "header line" must
//! not become a 300-MB error message).

/// Longest text quoted from an input in an error or a summary, in characters.
pub const MAX_QUOTED_CHARS: usize = 200;

/// `text` itself when it has at most `max_chars` characters; otherwise its first
/// `max_chars` characters, an ellipsis and its whole length in bytes.
pub fn prefix(text: &str, max_chars: usize) -> String {
    match text.char_indices().nth(max_chars) {
        None => text.to_owned(),
        Some((end, _)) => format!("{}… ({} bytes in all)", &text[..end], text.len()),
    }
}

/// [`prefix`] with [`MAX_QUOTED_CHARS`].
pub fn quoted(text: &str) -> String {
    prefix(text, MAX_QUOTED_CHARS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_text_is_kept_and_long_text_cut_with_its_length() {
        assert_eq!(prefix("abc", 3), "abc");
        assert_eq!(prefix("abcd", 3), "abc… (4 bytes in all)");
        // Cut at a character, not inside one.
        assert_eq!(prefix("ääää", 2), "ää… (8 bytes in all)");
        assert_eq!(
            quoted(&"x".repeat(10_000)).len(),
            200 + "… (10000 bytes in all)".len()
        );
    }
}
