//! Small helpers: the size of rayon's global thread pool, and long values cut
//! in messages.

/// Sizes rayon's global pool (`threads` = 0: all cores). Only the first call
/// in a process takes effect; results never depend on it.
pub fn init_threads(threads: usize) {
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global();
}

/// Longest word (run of non-space characters) kept whole in a message.
pub const MAX_WORD_CHARS: usize = 120;
/// Characters kept of a longer word.
pub const CUT_WORD_CHARS: usize = 80;
/// Longest message line.
pub const MAX_LINE_CHARS: usize = 2000;

/// `text` with every word longer than [`MAX_WORD_CHARS`] cut to its first
/// [`CUT_WORD_CHARS`] characters and `…(N bytes)`, and the whole at most
/// [`MAX_LINE_CHARS`] characters: a 50 MB bad value is not echoed back.
pub fn cut_long(text: &str) -> String {
    let mut out = String::with_capacity(text.len().min(MAX_LINE_CHARS + 16));
    let mut rest = text;
    while !rest.is_empty() {
        let split = rest.find(char::is_whitespace).unwrap_or(rest.len());
        let (word, tail) = rest.split_at(split);
        if word.chars().count() > MAX_WORD_CHARS {
            let keep: String = word.chars().take(CUT_WORD_CHARS).collect();
            out.push_str(&keep);
            out.push_str(&format!("…({} bytes)", word.len()));
        } else {
            out.push_str(word);
        }
        let space_end = tail
            .find(|c: char| !c.is_whitespace())
            .unwrap_or(tail.len());
        out.push_str(&tail[..space_end]);
        rest = &tail[space_end..];
        if out.chars().count() > MAX_LINE_CHARS {
            let keep: String = out.chars().take(MAX_LINE_CHARS).collect();
            return format!("{keep}…");
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_words_are_cut() {
        assert_eq!(cut_long("short words stay"), "short words stay");
        let long = "x".repeat(50_000);
        let cut = cut_long(&format!("bad value {long} here"));
        assert!(cut.starts_with("bad value xxx"));
        assert!(cut.ends_with("…(50000 bytes) here"), "{cut}");
        assert!(cut.len() < 200);
        let many = "word ".repeat(10_000);
        assert!(cut_long(&many).chars().count() <= MAX_LINE_CHARS + 1);
    }
}
