//! Scene files: a BlobTree in RON, one tagged enum variant per node type.
//!
//! ```ron
//! #![enable(unwrap_variant_newtypes)]
//! Scene(
//!     name: "blend-pair",
//!     root: Blend(children: [
//!         Primitive(skeleton: Point(center: (-0.6, 0.0, 0.0)), radius: 0.5),
//!         Primitive(skeleton: Point(center: (0.6, 0.0, 0.0)), radius: 0.5, color: (1.0, 0.2, 0.1)),
//!     ]),
//! )
//! ```
//!
//! Image textures (`Image(path: "textures/shell.png")`) are read at load, their paths taken
//! relative to the scene file; a missing or unreadable image is an error naming the scene file
//! and the image.
//!
//! Loading validates every rule (finite numbers, radii > 0, blend groups in range, invertible
//! matrices, operators with children, texture ranges, readable images, at most
//! [`MAX_SCENE_NODES`] nodes, nesting at most [`MAX_DEPTH`] deep) and reports the first
//! violation with the file, line and column: RON gives the place of what it refuses while
//! parsing; a rule checked on the finished tree names the node's path and the line and column
//! of its variant name, found by a light scan of the text ([`locate`]).

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::node::Node;

mod locate;

/// The largest number of nodes a scene file may hold.
pub const MAX_SCENE_NODES: usize = 4_000_000;
/// The deepest nesting a scene file may have (RON structures, each node counts a few).
pub const MAX_DEPTH: usize = 512;
/// The largest scene file read, in bytes.
pub const MAX_FILE_BYTES: u64 = 1 << 30;

/// A scene: an optional name and the root node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// A name for reports (default: empty).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub name: String,
    /// The model.
    pub root: Node,
}

/// A scene that could not be read.
#[derive(Debug)]
pub struct SceneError {
    /// The file (or `<string>`).
    pub path: PathBuf,
    /// 1-based line, 0 if the error is not tied to a place in the file.
    pub line: usize,
    /// 1-based column, 0 if unknown.
    pub col: usize,
    /// What was wrong.
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(
                f,
                "{}:{}:{}: {}",
                self.path.display(),
                self.line,
                self.col,
                self.message
            )
        } else {
            write!(f, "{}: {}", self.path.display(), self.message)
        }
    }
}

impl std::error::Error for SceneError {}

fn options() -> ron::Options {
    ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES)
        .with_recursion_limit(MAX_DEPTH)
}

impl Scene {
    /// Parses and validates a scene from text; `path` names it in errors, and image textures
    /// are resolved against its directory.
    pub fn from_str(text: &str, path: &Path) -> Result<Scene, SceneError> {
        let err = |line, col, message: String| SceneError {
            path: path.to_path_buf(),
            line,
            col,
            message,
        };
        // RON's place of a refused value; the node that holds it named in front.
        let mut scene: Scene = options().from_str(text).map_err(|e| {
            let (line, col) = (e.position.line, e.position.col);
            let message = match locate::node_around(text, line, col) {
                Some((kind, steps)) => format!("{kind} at {}: {}", steps_text(&steps), e.code),
                None => e.code.to_string(),
            };
            err(line, col, message)
        })?;
        let n = scene.root.count();
        if n > MAX_SCENE_NODES {
            return Err(err(
                0,
                0,
                format!("{n} nodes, more than the limit of {MAX_SCENE_NODES}"),
            ));
        }
        // A rule broken at a node: its path in words and its place in the text.
        let at_node = |at: &[usize], message: String| {
            let (line, col) = locate::node_position(text, at).unwrap_or((0, 0));
            err(line, col, message)
        };
        // Image textures: paths are relative to the scene file.
        let base = path.parent().unwrap_or(Path::new(""));
        if let Err(e) = scene.root.load_images(base) {
            let at = failing_image(&scene.root, base).unwrap_or_default();
            let kind = node_at(&scene.root, &at).map_or("TextureF", Node::kind_name);
            return Err(at_node(
                &at,
                format!("{kind} at {}: {e}", path_text(&scene.root, &at)),
            ));
        }
        if let Some((at, e)) = scene.root.find_structure_error() {
            return Err(at_node(&at, e.0));
        }
        Ok(scene)
    }

    /// Reads and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let err = |message: String| SceneError {
            path: path.to_path_buf(),
            line: 0,
            col: 0,
            message,
        };
        let meta = std::fs::metadata(path).map_err(|e| err(format!("cannot read: {e}")))?;
        if meta.len() > MAX_FILE_BYTES {
            return Err(err(format!(
                "the file is {} bytes, more than the limit of {MAX_FILE_BYTES}",
                meta.len()
            )));
        }
        let text = std::fs::read_to_string(path).map_err(|e| err(format!("cannot read: {e}")))?;
        Scene::from_str(&text, path)
    }

    /// The scene as RON text (readable by [`Scene::from_str`]; numbers round-trip exactly).
    pub fn to_ron(&self) -> String {
        let cfg = ron::ser::PrettyConfig::new()
            .struct_names(true)
            .indentor("  ".to_string())
            .extensions(ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES);
        options()
            .to_string_pretty(self, cfg)
            .expect("every node serialises")
    }
}

/// (parent kind, child index) steps in the words of the structure errors (see
/// [`path_text`]).
fn steps_text(steps: &[(String, usize)]) -> String {
    if steps.is_empty() {
        return "the root".to_string();
    }
    let words: Vec<String> = steps.iter().map(|(k, i)| format!("{k}[{i}]")).collect();
    words.join("/")
}

/// The node reached from `root` by the child indices `at`.
fn node_at<'a>(root: &'a Node, at: &[usize]) -> Option<&'a Node> {
    at.iter().try_fold(root, |n, &i| n.children().get(i))
}

/// The path of child indices `at` in the words of the structure errors: `the root`, or
/// `Blend[1]/Translate[0]` (each step the parent's kind and the child's index).
fn path_text(root: &Node, at: &[usize]) -> String {
    if at.is_empty() {
        return "the root".to_string();
    }
    let mut n = root;
    let mut steps = Vec::with_capacity(at.len());
    for &i in at {
        steps.push(format!("{}[{i}]", n.kind_name()));
        match n.children().get(i) {
            Some(c) => n = c,
            None => break,
        }
    }
    steps.join("/")
}

/// The first texture node (depth first, as [`Node::load_images`] goes) whose images cannot be
/// read: its child indices from `root`. Only called after a load failed, to place the error.
fn failing_image(root: &Node, base: &Path) -> Option<Vec<usize>> {
    fn walk(n: &Node, base: &Path, at: &mut Vec<usize>) -> bool {
        if let Node::TextureF { texture, .. } | Node::TextureG { texture, .. } = n
            && texture.clone().load_images(base).is_err()
        {
            return true;
        }
        for (i, c) in n.children().iter().enumerate() {
            at.push(i);
            if walk(c, base, at) {
                return true;
            }
            at.pop();
        }
        false
    }
    let mut at = Vec::new();
    walk(root, base, &mut at).then_some(at)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Scene, SceneError> {
        Scene::from_str(s, Path::new("test.ron"))
    }

    #[test]
    fn every_node_kind_round_trips() {
        let scene = parse(include_str!("../../volumes/every-node.ron")).unwrap();
        let text = scene.to_ron();
        let back = parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(back, scene);
        // Every node kind is present in the text.
        for k in [
            "Primitive",
            "Point",
            "Segment",
            "TaperedSegment",
            "Cone",
            "Circle",
            "Disc",
            "Union",
            "Intersection",
            "Difference",
            "Blend",
            "SuperBlend",
            "Controlled",
            "Translate",
            "Scale",
            "Rotate",
            "Transform",
            "Twist",
            "Taper",
            "Bend",
        ] {
            assert!(text.contains(k), "{k} missing from\n{text}");
        }
    }

    #[test]
    fn errors_name_the_line() {
        let text = "Scene(\n  root: Blend(children: [\n    Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: 1.0),\n    Primitive(\n      skeleton: Point(center: (1.0, 0.0, 0.0)),\n\n      radius: -2.0,\n    ),\n  ]),\n)\n";
        let e = parse(text).unwrap_err();
        assert_eq!(e.line, 7, "{e}");
        assert!(e.message.contains("radius"), "{e}");
        assert!(e.to_string().starts_with("test.ron:7:"), "{e}");
    }

    #[test]
    fn validation_rules() {
        let cases = [
            (
                "Scene(root: Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: 0.0))",
                "radius",
            ),
            (
                "Scene(root: Primitive(skeleton: Point(center: (0.0, inf, 0.0)), radius: 1.0))",
                "finite",
            ),
            ("Scene(root: Union(children: []))", "at least one child"),
            (
                "Scene(root: Controlled(groups: [[0, 5]], children: [Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: 1.0)]))",
                "names child 5",
            ),
            (
                "Scene(root: SuperBlend(n: 0.5, children: [Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: 1.0)]))",
                "exponent",
            ),
            (
                "Scene(root: Transform(matrix: ((1.0, 0.0, 0.0, 0.0), (2.0, 0.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0)), child: Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: 1.0)))",
                "invertible",
            ),
            (
                "Scene(root: Bend(degrees: 270.0, distance: 1.0, child: Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: 1.0)))",
                "bend angle",
            ),
            ("Scene(root: Sphere())", "Sphere"),
        ];
        for (text, needle) in cases {
            let e = parse(text).expect_err(text);
            assert!(e.to_string().contains(needle), "{text}: {e}");
        }
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_crash() {
        let mut text = String::from("Scene(root: ");
        for _ in 0..5000 {
            text.push_str("Translate(offset: (0.0, 0.0, 0.0), child: ");
        }
        text.push_str("Primitive(skeleton: Point(center: (0.0, 0.0, 0.0)), radius: 1.0)");
        for _ in 0..5000 {
            text.push(')');
        }
        text.push(')');
        assert!(parse(&text).is_err());
    }
}
