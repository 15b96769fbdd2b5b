//! A pre-scan of a URDF before the XML parser sees it: a size limit
//! ([`MAX_URDF_BYTES`]), a nesting-depth limit ([`MAX_URDF_DEPTH`]) and
//! limits on the links and joints ([`MAX_URDF_LINKS`]) and on the shapes
//! ([`MAX_URDF_SHAPES`], `<collision>` and `<visual>` elements), so a
//! hostile file (say 50 000 nested elements, or 30 000 boxes on one link,
//! whose loading costs quadratic time and gigabytes in rapier) is refused in
//! one line instead of overflowing the parser's stack, taking quadratic
//! time or aborting on memory.
//!
//! The scan is a linear pass over the bytes that knows just enough XML to
//! count open elements: comments, CDATA sections, processing instructions
//! and declarations (`<!DOCTYPE …>`) are skipped, quoted attribute values
//! may hold `>`, and `<a/>` opens nothing. It does not validate; the parser
//! reports every other error.

use std::path::Path;

use anyhow::{Result, bail};

use crate::limits::{MAX_URDF_BYTES, read_text_limited};

/// Deepest element nesting accepted (a URDF needs about 5: robot, link,
/// visual, geometry, mesh).
pub const MAX_URDF_DEPTH: usize = 64;

/// Most `<link>` elements, and most `<joint>` elements, accepted (the arm
/// has 9 links and 8 joints).
pub const MAX_URDF_LINKS: usize = 256;

/// Most `<collision>` and `<visual>` elements together accepted (the arm
/// has 20; rapier's loading cost grows with the square of the shapes on a
/// link: 8 000 boxes took 10.6 s and 552 MB, 1 024 take about 0.2 s).
pub const MAX_URDF_SHAPES: usize = 1024;

/// What [`scan`] counts in URDF text.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct UrdfScan {
    /// Deepest element nesting (counted up to the scan's limit + 1).
    pub depth: usize,
    /// `<link>` elements.
    pub links: usize,
    /// `<joint>` elements.
    pub joints: usize,
    /// `<collision>` and `<visual>` elements.
    pub shapes: usize,
}

/// The deepest element nesting of `text`, counted up to `limit + 1` (the
/// scan stops there).
pub fn nesting_depth(text: &str, limit: usize) -> usize {
    scan(text, limit).depth
}

/// One linear pass over `text` (see the [module](self) docs): its nesting
/// depth, counted up to `limit + 1` (the scan stops there), and its links,
/// joints and shapes.
pub fn scan(text: &str, limit: usize) -> UrdfScan {
    let b = text.as_bytes();
    let find = |from: usize, pat: &[u8]| -> Option<usize> {
        b.get(from..)?
            .windows(pat.len())
            .position(|w| w == pat)
            .map(|p| from + p)
    };
    let (mut i, mut depth, mut deepest) = (0usize, 0usize, 0usize);
    let mut counts = UrdfScan::default();
    // The element's name: the bytes after `<` up to a space, `/` or `>`.
    let name_of = |from: usize| -> &[u8] {
        let rest = &b[from..];
        let n = rest
            .iter()
            .position(|c| c.is_ascii_whitespace() || matches!(c, b'/' | b'>'))
            .unwrap_or(rest.len());
        &rest[..n]
    };
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &b[i..];
        let end = if rest.starts_with(b"<!--") {
            find(i + 4, b"-->").map(|e| e + 3)
        } else if rest.starts_with(b"<![CDATA[") {
            find(i + 9, b"]]>").map(|e| e + 3)
        } else if rest.starts_with(b"<?") {
            find(i + 2, b"?>").map(|e| e + 2)
        } else if rest.starts_with(b"<!") {
            // A declaration, maybe with an internal subset in brackets.
            let mut j = i + 2;
            let mut brackets = 0usize;
            let mut quote = None;
            let mut end = None;
            while j < b.len() {
                let c = b[j];
                match quote {
                    Some(q) if c == q => quote = None,
                    Some(_) => {}
                    None => match c {
                        b'"' | b'\'' => quote = Some(c),
                        b'[' => brackets += 1,
                        b']' => brackets = brackets.saturating_sub(1),
                        b'>' if brackets == 0 => {
                            end = Some(j + 1);
                            break;
                        }
                        _ => {}
                    },
                }
                j += 1;
            }
            end
        } else {
            // A start or end tag: up to the `>` outside quotes.
            let closing = rest.starts_with(b"</");
            let mut j = i + 1;
            let mut quote = None;
            let mut end = None;
            while j < b.len() {
                let c = b[j];
                match quote {
                    Some(q) if c == q => quote = None,
                    Some(_) => {}
                    None => match c {
                        b'"' | b'\'' => quote = Some(c),
                        b'>' => {
                            end = Some(j + 1);
                            break;
                        }
                        _ => {}
                    },
                }
                j += 1;
            }
            if let Some(e) = end {
                let self_closing = e >= 2 && b[e - 2] == b'/';
                if closing {
                    depth = depth.saturating_sub(1);
                } else {
                    match name_of(i + 1) {
                        b"link" => counts.links += 1,
                        b"joint" => counts.joints += 1,
                        b"collision" | b"visual" => counts.shapes += 1,
                        _ => {}
                    }
                    if !self_closing {
                        depth += 1;
                        deepest = deepest.max(depth);
                        if deepest > limit {
                            counts.depth = deepest;
                            return counts;
                        }
                    }
                }
            }
            end
        };
        match end {
            Some(e) => i = e,
            // Unterminated: the parser will say so.
            None => break,
        }
    }
    counts.depth = deepest;
    counts
}

/// Refuses URDF text nested deeper than [`MAX_URDF_DEPTH`] or with more
/// links, joints or shapes than [`MAX_URDF_LINKS`] and [`MAX_URDF_SHAPES`];
/// `shown` names it in the message.
pub fn check_urdf_text(text: &str, shown: &str) -> Result<()> {
    let counts = scan(text, MAX_URDF_DEPTH);
    if counts.depth > MAX_URDF_DEPTH {
        bail!(
            "URDF {shown} is nested deeper than {MAX_URDF_DEPTH} elements; refused before parsing"
        );
    }
    for (what, n, max) in [
        ("<link> elements", counts.links, MAX_URDF_LINKS),
        ("<joint> elements", counts.joints, MAX_URDF_LINKS),
        (
            "<collision> and <visual> elements",
            counts.shapes,
            MAX_URDF_SHAPES,
        ),
    ] {
        if n > max {
            bail!("URDF {shown} has {n} {what}, above the limit of {max}; refused before parsing");
        }
    }
    Ok(())
}

/// Reads a URDF file within [`MAX_URDF_BYTES`] and checks its nesting
/// ([`check_urdf_text`]); returns its text. Call it before handing the
/// path or the text to the simulator.
pub fn read_urdf(path: &Path) -> Result<String> {
    let text = read_text_limited(path, MAX_URDF_BYTES, "URDF")?;
    check_urdf_text(&text, &path.display().to_string())?;
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_counts_open_elements_only() {
        let urdf = r#"<?xml version="1.0"?>
<!DOCTYPE robot [ <!ENTITY x "<a>"> ]>
<!-- <not><counted> -->
<robot name="a>b"><link name="l"><visual><geometry><box size="1 1 1"/></geometry></visual></link>
<![CDATA[<x><y><z>]]></robot>"#;
        assert_eq!(nesting_depth(urdf, 100), 4);
        let deep = format!("{}{}", "<a>".repeat(50_000), "</a>".repeat(50_000));
        assert_eq!(nesting_depth(&deep, MAX_URDF_DEPTH), MAX_URDF_DEPTH + 1);
        assert!(check_urdf_text(&deep, "deep.urdf").is_err());
        assert!(check_urdf_text(urdf, "ok.urdf").is_ok());
        assert_eq!(nesting_depth("<a><b", 10), 1);
        let counts = scan(include_str!("../../../robots/arm7.urdf"), MAX_URDF_DEPTH);
        assert_eq!((counts.links, counts.joints), (9, 8), "{counts:?}");
        assert!(counts.shapes >= 18 && counts.shapes < 40, "{counts:?}");
        let boxes = format!(
            "<robot>{}</robot>",
            "<link name=\"l\"><collision><geometry><box size=\"1 1 1\"/></geometry></collision></link>"
                .repeat(2)
        );
        assert_eq!(scan(&boxes, 64).shapes, 2);
        assert_eq!(scan(&boxes, 64).links, 2);
    }
}
