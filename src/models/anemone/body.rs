//! The body: a column (tapered line) standing on a pedal disc (the foot) and carrying the
//! oral disc, with the tentacle crown, all blended (Σ).

use super::params::AnemoneParams;
use super::tentacles::{Tentacle, tentacle_crown};
use super::{color, part};
use crate::blobtree::{Invalid, Node};

/// Height of the oral disc's mid-plane for a foot (pedal disc mid-plane) at `foot_y`.
pub fn disc_height(p: &AnemoneParams, foot_y: f64) -> f64 {
    foot_y + p.column_height
}

/// The column with foot and oral disc, for a foot at height `foot_y` (no tentacles).
pub fn column(p: &AnemoneParams, foot_y: f64) -> Result<Vec<Node>, Invalid> {
    let top = disc_height(p, foot_y);
    Ok(vec![
        // The column's line starts one radius above the foot and ends one radius below the
        // oral disc, so its round ends do not poke through the flat sole or dome the disc.
        Node::try_tapered_segment(
            [0.0, foot_y + p.column_radius_base, 0.0],
            [0.0, top - p.column_radius_top, 0.0],
            p.column_radius_base,
            p.column_radius_top,
        )?
        .with_color(color::COLUMN)
        .with_part(part::COLUMN),
        Node::try_disc(
            [0.0, foot_y, 0.0],
            [0.0, 1.0, 0.0],
            p.foot_radius,
            p.foot_thickness,
        )?
        .with_color(color::COLUMN)
        .with_part(part::COLUMN),
        Node::try_disc(
            [0.0, top, 0.0],
            [0.0, 1.0, 0.0],
            p.disc_radius,
            p.disc_thickness,
        )?
        .with_color(color::ORAL_DISC)
        .with_part(part::ORAL_DISC),
    ])
}

/// The whole anemone: Σ(column, foot, oral disc, ∪ tentacles): the tentacles are blended to
/// the body.
pub fn anemone(p: &AnemoneParams, foot_y: f64, ts: &[Tentacle]) -> Result<Node, Invalid> {
    let mut children = column(p, foot_y)?;
    children.push(tentacle_crown(ts)?);
    Ok(Node::blend(children))
}
