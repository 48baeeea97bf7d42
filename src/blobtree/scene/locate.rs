//! Where a node stands in a scene's text.
//!
//! RON's deserializer reports a position only for the errors it finds itself (syntax, a
//! number a validating type refuses); the rules checked on the finished tree (an operator
//! with no children, a texture's ranges, an image that cannot be read) know the node only by
//! its path of child indices. This is a light scan of the RON source that follows such a path
//! from the scene's `root` down through the `children: [...]` lists and `child:` fields and
//! returns the line and column of the node's opening token, its variant name.
//!
//! It reads only as much RON as that needs: comments, strings (plain, raw, byte), character
//! literals, brackets and the `name: value` fields of a struct, and skips every value it
//! does not descend into without looking inside. Text it does not recognise gives `None`
//! (the error is then reported without a position), never a wrong place. It runs only after
//! RON has parsed the text, so the text is well formed, and its work is one pass over at
//! most the text before the node.

/// The 1-based line and column (counted in characters) of the first token of the node
/// reached from the scene's root by the child indices `at` (empty: the root itself).
pub(super) fn node_position(text: &str, at: &[usize]) -> Option<(usize, usize)> {
    let mut s = Scanner::at_root(text)?;
    for &k in at {
        s.open_node()?;
        match s.field(&["children", "child"])? {
            "children" => {
                s.expect(b'[')?;
                for _ in 0..k {
                    s.skip_value()?;
                    s.trivia();
                    s.expect(b',')?;
                }
            }
            _ if k == 0 => {}
            _ => return None,
        }
    }
    s.trivia();
    // A node starts with its variant name.
    s.peek().filter(|c| is_ident_start(*c))?;
    Some(line_col(text, s.i))
}

/// The node of the scene text whose text holds the place `line`:`col` (1-based, columns in
/// characters, as RON reports them), the innermost one: its kind and the path to it as
/// (parent kind, child index) steps. `None` for a place outside the root node, or text the
/// scan does not follow.
pub(super) fn node_around(
    text: &str,
    line: usize,
    col: usize,
) -> Option<(String, Vec<(String, usize)>)> {
    let at = offset_of(text, line, col)?;
    let mut s = Scanner::at_root(text)?;
    s.trivia();
    if !s.holds(at) {
        return None;
    }
    let mut steps = Vec::new();
    loop {
        let kind = s.clone().ident()?.to_string();
        s.open_node()?;
        let inner = match s.field(&["children", "child"]) {
            Some("children") => {
                s.expect(b'[')?;
                let mut k = 0;
                loop {
                    s.trivia();
                    if s.peek() == Some(b']') {
                        break None;
                    }
                    if s.holds(at) {
                        break Some(k);
                    }
                    s.skip_value()?;
                    s.trivia();
                    if s.peek() != Some(b',') {
                        break None;
                    }
                    s.i += 1;
                    k += 1;
                }
            }
            Some(_) => {
                s.trivia();
                s.holds(at).then_some(0)
            }
            None => None,
        };
        match inner {
            Some(k) => steps.push((kind, k)),
            None => return Some((kind, steps)),
        }
    }
}

/// The byte offset of 1-based `line`:`col` (columns in characters) in `text`.
fn offset_of(text: &str, line: usize, col: usize) -> Option<usize> {
    let start = if line <= 1 {
        0
    } else {
        text.match_indices('\n').nth(line - 2)?.0 + 1
    };
    let rest = &text[start..];
    let within = rest
        .char_indices()
        .map(|(i, _)| i)
        .chain(std::iter::once(rest.len()))
        .nth(col.saturating_sub(1))?;
    Some(start + within)
}

/// The 1-based line and column (in characters) of byte offset `at` of `text`.
fn line_col(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..at];
    let line = 1 + before.bytes().filter(|&c| c == b'\n').count();
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, 1 + before[start..].chars().count())
}

fn is_ident_start(c: u8) -> bool {
    c.is_ascii_alphabetic() || c == b'_'
}

fn is_ident(c: u8) -> bool {
    c.is_ascii_alphanumeric() || c == b'_'
}

/// A cursor over the scene's bytes. Every method that does not find what it expects
/// returns `None` and the whole scan gives up.
#[derive(Clone, Copy)]
struct Scanner<'a> {
    b: &'a [u8],
    i: usize,
}

impl<'a> Scanner<'a> {
    /// A scanner of `text` past `Scene(` (or `(`: the scene struct, named or not) and the
    /// `root:` field name, at the root node's value.
    fn at_root(text: &'a str) -> Option<Scanner<'a>> {
        let mut s = Scanner {
            b: text.as_bytes(),
            i: 0,
        };
        s.inner_attributes()?;
        s.trivia();
        if s.ident().is_some() {
            s.trivia();
        }
        s.expect(b'(')?;
        s.field(&["root"])?;
        Some(s)
    }

    /// Whether the value starting at the cursor holds byte offset `at` (its end included,
    /// where RON reports errors of the value as a whole; a value the text leaves open holds
    /// everything after its start).
    fn holds(&self, at: usize) -> bool {
        let mut end = *self;
        let close = if end.skip_value().is_some() {
            end.i
        } else {
            self.b.len()
        };
        self.i <= at && at <= close
    }

    fn peek(&self) -> Option<u8> {
        self.b.get(self.i).copied()
    }

    fn peek_at(&self, k: usize) -> Option<u8> {
        self.b.get(self.i + k).copied()
    }

    /// Skips whitespace and comments (`//` to the end of the line, `/* */` nested).
    fn trivia(&mut self) {
        loop {
            match (self.peek(), self.peek_at(1)) {
                (Some(c), _) if c.is_ascii_whitespace() => self.i += 1,
                (Some(b'/'), Some(b'/')) => {
                    while self.peek().is_some_and(|c| c != b'\n') {
                        self.i += 1;
                    }
                }
                (Some(b'/'), Some(b'*')) => {
                    self.i += 2;
                    let mut depth = 1usize;
                    while depth > 0 {
                        match (self.peek(), self.peek_at(1)) {
                            (None, _) => return,
                            (Some(b'*'), Some(b'/')) => {
                                depth -= 1;
                                self.i += 2;
                            }
                            (Some(b'/'), Some(b'*')) => {
                                depth += 1;
                                self.i += 2;
                            }
                            _ => self.i += 1,
                        }
                    }
                }
                _ => return,
            }
        }
    }

    /// `#![enable(...)]` lines before the value.
    fn inner_attributes(&mut self) -> Option<()> {
        loop {
            self.trivia();
            if self.peek() != Some(b'#') {
                return Some(());
            }
            self.i += 1;
            self.trivia();
            self.expect(b'!')?;
            self.trivia();
            if self.peek() != Some(b'[') {
                return None;
            }
            self.skip_group()?;
        }
    }

    /// Skips the bracketed group that opens at the cursor, up to its matching close.
    fn skip_group(&mut self) -> Option<()> {
        self.i += 1;
        self.skip_value()?;
        while self.peek()? == b',' {
            self.i += 1;
            self.skip_value()?;
        }
        matches!(self.peek()?, b')' | b']' | b'}').then(|| self.i += 1)
    }

    /// `c` after optional trivia, consumed.
    fn expect(&mut self, c: u8) -> Option<()> {
        self.trivia();
        (self.peek() == Some(c)).then(|| self.i += 1)
    }

    /// An identifier at the cursor (`r#name` too), consumed.
    fn ident(&mut self) -> Option<&'a str> {
        let start = self.i;
        if self.peek() == Some(b'r') && self.peek_at(1) == Some(b'#') {
            self.i += 2;
        }
        if !self.peek().is_some_and(is_ident_start) {
            self.i = start;
            return None;
        }
        let from = self.i;
        while self.peek().is_some_and(is_ident) {
            self.i += 1;
        }
        std::str::from_utf8(&self.b[from..self.i]).ok()
    }

    /// A string literal at the cursor (`"…"` with escapes), consumed.
    fn string(&mut self) -> Option<()> {
        self.i += 1;
        loop {
            match self.peek()? {
                b'\\' => self.i += 2,
                b'"' => {
                    self.i += 1;
                    return Some(());
                }
                _ => self.i += 1,
            }
        }
    }

    /// The length of `r` or `br` when a raw string starts at the cursor (`r"`, `r#"`, …;
    /// `r#name` is a raw identifier instead).
    fn raw_string_prefix(&self) -> Option<usize> {
        let k = match (self.peek(), self.peek_at(1)) {
            (Some(b'r'), _) => 1,
            (Some(b'b'), Some(b'r')) => 2,
            _ => return None,
        };
        let mut j = k;
        while self.peek_at(j) == Some(b'#') {
            j += 1;
        }
        (self.peek_at(j) == Some(b'"')).then_some(k)
    }

    /// A raw string at the cursor, after its `r` (or `br`): `#…#"…"#…#`, consumed.
    fn raw_string(&mut self) -> Option<()> {
        let mut hashes = 0;
        while self.peek() == Some(b'#') {
            hashes += 1;
            self.i += 1;
        }
        if self.peek() != Some(b'"') {
            return None;
        }
        self.i += 1;
        loop {
            if self.peek()? == b'"' && (1..=hashes).all(|k| self.peek_at(k) == Some(b'#')) {
                self.i += 1 + hashes;
                return Some(());
            }
            self.i += 1;
        }
    }

    /// A character literal at the cursor (`'x'`, `'\n'`, `'\u{…}'`), consumed.
    fn char_lit(&mut self) -> Option<()> {
        self.i += 1;
        loop {
            match self.peek()? {
                b'\\' => self.i += 2,
                b'\'' => {
                    self.i += 1;
                    return Some(());
                }
                _ => self.i += 1,
            }
        }
    }

    /// Skips one value: up to the `,` or closing bracket that ends it at its own level.
    fn skip_value(&mut self) -> Option<()> {
        self.trivia();
        let mut depth = 0usize;
        loop {
            let Some(c) = self.peek() else {
                return (depth == 0).then_some(());
            };
            match c {
                b'"' => self.string()?,
                b'\'' => self.char_lit()?,
                b'/' if matches!(self.peek_at(1), Some(b'/' | b'*')) => self.trivia(),
                b'(' | b'[' | b'{' => {
                    depth += 1;
                    self.i += 1;
                }
                b')' | b']' | b'}' => {
                    if depth == 0 {
                        return Some(());
                    }
                    depth -= 1;
                    self.i += 1;
                }
                b',' if depth == 0 => return Some(()),
                c if is_ident_start(c) => {
                    if let Some(k) = self.raw_string_prefix() {
                        self.i += k;
                        self.raw_string()?;
                    } else {
                        self.ident()?;
                    }
                }
                _ => self.i += 1,
            }
        }
    }

    /// Steps into a node value: its variant name and `(`; a newtype variant written
    /// without the `unwrap_variant_newtypes` extension (`Controlled((…))`,
    /// `Controlled(Controlled(…))`) one level further.
    fn open_node(&mut self) -> Option<()> {
        self.trivia();
        self.ident()?;
        self.expect(b'(')?;
        self.trivia();
        let save = self.i;
        if self.peek() == Some(b'(') {
            self.i += 1;
        } else if self.ident().is_some() {
            self.trivia();
            if self.peek() == Some(b'(') {
                self.i += 1;
            } else {
                self.i = save;
            }
        }
        Some(())
    }

    /// Inside a struct's parentheses: finds the field named one of `names` and leaves the
    /// cursor at its value; returns the name found.
    fn field(&mut self, names: &[&'static str]) -> Option<&'static str> {
        loop {
            self.trivia();
            let name = self.ident()?;
            self.expect(b':')?;
            if let Some(found) = names.iter().find(|n| **n == name) {
                return Some(*found);
            }
            self.skip_value()?;
            self.trivia();
            match self.peek()? {
                b',' => self.i += 1,
                _ => return None,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The position of the first occurrence of `marker` in `text`, counted by hand.
    fn at_marker(text: &str, marker: &str) -> (usize, usize) {
        let i = text.find(marker).expect("marker in text");
        let line = text[..i].matches('\n').count() + 1;
        let col = text[..i].rsplit('\n').next().unwrap().chars().count() + 1;
        (line, col)
    }

    #[test]
    fn follows_children_and_child_through_comments_and_strings() {
        let text = "#![enable(unwrap_variant_newtypes)]\n// a comment with Blend(children: [\nScene(\n  name: \"x), ] /* not a comment\",\n  root: /* c */ Blend(children: [\n    Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: 1.0), // (\n    Translate(offset: (1.0, 2.0, 3.0), child: TextureF(texture: Image(path: r#\"a\"b\"#), child: Union(children: []))),\n  ]),\n)\n";
        // (The comment holds a "Blend(" too: the marker is the one of the root.)
        assert_eq!(
            node_position(text, &[]),
            Some(at_marker(text, "Blend(children: [\n    Primitive"))
        );
        assert_eq!(
            node_position(text, &[0]),
            Some(at_marker(text, "Primitive"))
        );
        assert_eq!(
            node_position(text, &[1]),
            Some(at_marker(text, "Translate"))
        );
        assert_eq!(
            node_position(text, &[1, 0]),
            Some(at_marker(text, "TextureF"))
        );
        assert_eq!(
            node_position(text, &[1, 0, 0]),
            Some(at_marker(text, "Union"))
        );
        // A path the text does not hold: no position rather than a wrong one.
        assert_eq!(node_position(text, &[1, 1]), None);
        assert_eq!(node_position(text, &[5]), None);
    }

    #[test]
    fn the_node_around_a_place() {
        let text = "Scene(root: Blend(children: [\n  Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: -2.0),\n  Translate(offset: (1.0, 0.0, 0.0), child: Controlled(groups: [[0, 5]], children: [Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: 1.0)])),\n]))\n";
        let place = |marker: &str, after: usize| {
            let (l, c) = at_marker(text, marker);
            (l, c + after)
        };
        // Just after the number, where RON reports a value its type refuses.
        let (l, c) = place("-2.0", 4);
        assert_eq!(
            node_around(text, l, c),
            Some(("Primitive".to_string(), vec![("Blend".into(), 0)]))
        );
        // Just after the controlled blend's closing parenthesis (its groups refused).
        let (l, c) = place("1.0)])", 6);
        assert_eq!(
            node_around(text, l, c),
            Some((
                "Controlled".to_string(),
                vec![("Blend".into(), 1), ("Translate".into(), 0)]
            ))
        );
        // Before the root: no node.
        assert_eq!(node_around(text, 1, 3), None);
    }

    #[test]
    fn newtype_variants_written_out_and_columns_in_characters() {
        let text = "(root: Controlled(Controlled(groups: [[0]], children: [\n  /* é */ Union(children: [])])))";
        // "é" is two bytes and one character: the column counts characters.
        assert_eq!(node_position(text, &[0]), Some(at_marker(text, "Union")));
        assert_eq!(at_marker(text, "Union"), (2, 11));
    }
}
