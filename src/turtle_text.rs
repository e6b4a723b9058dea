//! Writing Turtle text by hand, for generated models that people read and
//! diff: stable order, one block per subject; and the lexical forms every
//! writer of RDF terms shares (an escaped string, an `xsd:double`, an IRI
//! path segment). Knows no vocabulary and no model: the product models, the
//! plan lifecycle and `graph_emitter` all write through it.

/// Accumulates prefixes, comments and subject blocks.
pub struct TurtleWriter {
    out: String,
}

impl TurtleWriter {
    pub fn new() -> Self {
        TurtleWriter { out: String::new() }
    }

    pub fn prefixes(&mut self, prefixes: &[(&str, &str)]) {
        for (p, ns) in prefixes {
            self.out.push_str(&format!("@prefix {p}: <{ns}> .\n"));
        }
        self.out.push('\n');
    }

    pub fn comment(&mut self, text: &str) {
        for line in text.lines() {
            self.out.push_str(&format!("# {line}\n"));
        }
        self.out.push('\n');
    }

    /// A complete subject block ending in " .\n".
    pub fn block(&mut self, text: &str) {
        self.out.push_str(text);
        self.out.push('\n');
    }

    pub fn finish(self) -> String {
        self.out
    }
}

impl Default for TurtleWriter {
    fn default() -> Self {
        Self::new()
    }
}

/// Escapes a string for a Turtle `"..."` literal.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            '\n' => o.push_str("\\n"),
            '\r' => o.push_str("\\r"),
            '\t' => o.push_str("\\t"),
            c => o.push(c),
        }
    }
    o
}

/// A name made safe for an IRI path segment: ASCII letters, digits, `-`.
pub fn slug(s: &str) -> String {
    let mut o: String = s.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '-' }).collect();
    while o.contains("--") {
        o = o.replace("--", "-");
    }
    o.trim_matches('-').to_owned()
}

/// A finite f64 as an `xsd:double` Turtle literal (always with an exponent,
/// so Turtle reads it as a double, not a decimal).
pub fn num(v: f64) -> String {
    let v = if v == 0.0 { 0.0 } else { v }; // no "-0"
    let s = format!("{v:e}");
    if s.contains('e') {
        s.replace("e", "E")
    } else {
        format!("{s}E0")
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn num_writes_doubles() {
        assert_eq!(super::num(0.0), "0E0");
        assert_eq!(super::num(-0.0), "0E0");
        assert_eq!(super::num(20.0), "2E1");
        assert_eq!(super::num(0.05), "5E-2");
    }

    #[test]
    fn slug_of_feature_names() {
        assert_eq!(super::slug("hole_1"), "hole-1");
        assert_eq!(super::slug("Bore Ø20"), "bore-20");
    }
}
