//! The BlobTree model: skeletal primitives, operators, warps and attributes; its compiled
//! flat form; point, batch and interval evaluation.
//!
//! Build a tree of [`Node`]s (in Rust or from a RON scene, `scene`), compile it to a
//! [`Model`], then evaluate its [`Program`] with an [`Evaluator`] or bound it over boxes with
//! [`Model::bounds`]. The sampler prunes programs per cell with [`Program::prune`].
//!
//! ```
//! use whorl::blobtree::{Model, Node};
//! use glam::Vec3A;
//! let tree = Node::blend(vec![Node::point([-0.6, 0.0, 0.0], 0.5), Node::point([0.6, 0.0, 0.0], 0.5)]);
//! let model = Model::compile(&tree).unwrap();
//! assert!(model.field(Vec3A::new(0.6, 0.0, 0.0)) > 0.5); // inside
//! let b = whorl::blobtree::Aabb::new(Vec3A::splat(3.0), Vec3A::splat(4.0));
//! assert_eq!(model.interval(&b).hi, 0.0); // far away: nothing there
//! ```

mod bounds;
pub use bounds::Bound;
mod eval;
pub(crate) mod falloff;
mod fastmath;
mod interval;
mod model;
mod node;
mod program;
pub(crate) mod scene;
mod skeleton;
mod texture;
mod warp;

pub use eval::{Batch, Evaluator, Sample, Want};
pub use falloff::{Falloff, ISO};
pub use interval::{Aabb, Interval};
pub use model::{CompileError, MAX_NODES, Model, Prim, Space};
pub use node::{
    BendAngle, Color, Controlled, Direction, Exponent, Finite, Invalid, MAX_CHILDREN, Matrix, Node,
    NonNegative, Positive, Radius, ScaleFactors, Skeleton, Vector,
};
pub use program::{Instr, Op, Program, SpaceRef};
pub use scene::{Scene, SceneError};
pub use skeleton::Shape;
pub use texture::{
    ImageData, ShellTextures, Support, TexRef, Texture, TextureError, Uv, shell_textures,
};
pub use warp::Warp;
