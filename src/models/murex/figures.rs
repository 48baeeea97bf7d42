//! The set-ups of the chapter's figures 10.4–10.11 as models (`whorl figures` renders them).
//! All are turned [`upright`] like the full shell, so they overlay it.

use super::aperture::{
    aperture, aperture_generating_surface, aperture_whorl, body_with_opening, inside_wall,
};
use super::body::{
    b_point, body_from_sections, generating_surface, section_angle, vb_whorl, whorl_section,
};
use super::bumps::{BumpStage, bump_section_staged};
use super::canal::axial_row;
use super::params::MurexParams;
use super::varix::{VarixStage, varix_angle, varix_base_staged};
use super::{color, end_angle, murex, part, upright};
use crate::blobtree::{Invalid, Node};
use crate::models::ParamsError;

/// Every figure set-up with the default parameters and seed 1: (name, tree).
pub fn figure_models() -> Vec<(String, Node)> {
    // Unreachable failure: the defaults are constants that every figure test builds.
    figure_models_with(&MurexParams::default(), 1).expect("the default murex figures build")
}

/// Every figure set-up for given parameters and seed: (name, tree).
///
/// * `fig-10.4-radius-{0.5,1.0,1.5}`: five points of one section on the helico-spiral as
///   their radius grows.
/// * `fig-10.5-uncontrolled`, `fig-10.5-controlled`: four whorls, twelve point-only sections
///   alternately dark and light, all blended vs. controlled blending (eq 10.8).
/// * `fig-10.6-generating-surface`, `fig-10.6-whorl`: B_g (eq 10.9, one instance placed at
///   the end of the body) and the whorl it makes.
/// * `fig-10.7-spines`, `-ridge`, `-final`: the three varix stages on the last section
///   (its generating surface the point alone, without the canal).
/// * `fig-10.8-plain`, `-shaped`, `-final`: the three bump stages on the same section.
/// * `fig-10.9-straight`, `fig-10.9-bent`: the axial rows on the last whorl.
/// * `fig-10.10-generating-surface`, `-apwhorl`, `-aperture`: eq 10.17 (one instance at the
///   end of the body), 10.18, 10.19.
/// * `fig-10.11-opening`, `fig-10.11-inside-wall`: the last whorl minus the aperture
///   (eq 10.20), then with the inside wall (eq 10.21).
/// * `fig-10.2-section` ([`SECTION_PANEL`]): the hollow shell (`wall`, or
///   [`FIGURE_WALL`] when unset) whose longitudinal cross-section figure 10.2 shows (the
///   figure renderer cuts it).
/// * `murex`: the whole shell (eq 10.23).
///
/// The parameters are checked as [`murex`] checks them: an error, never a panic.
pub fn figure_models_with(p: &MurexParams, seed: u64) -> Result<Vec<(String, Node)>, ParamsError> {
    p.validate()?;
    let up = |n: Node| upright(n, end_angle(p));
    let last_w = p.w_count - 1;
    let last_v = p.v_count;
    let mut out: Vec<(String, Node)> = Vec::new();

    // Figure 10.4: one section of bare points, radius growing.
    for r in [0.5, 1.0, 1.5] {
        let g = Node::point([0.0; 3], r)
            .with_part(part::BODY)
            .with_color(color::BODY);
        out.push((
            format!("fig-10.4-radius-{r:.1}"),
            up(whorl_section(p, &g, last_w, last_v)?)?,
        ));
    }

    // Figure 10.5: four whorls, twelve sections, alternating colours.
    let whorls = 4.min(p.w_count);
    let sections: Vec<Node> = (0..whorls)
        .flat_map(|w| (1..=p.v_count).map(move |v| (w, v)))
        .enumerate()
        .map(|(k, (w, v))| {
            let c = if k % 2 == 0 {
                color::DARK
            } else {
                color::LIGHT
            };
            let g = Node::try_point([0.0; 3], p.g_point_radius)?
                .with_part(part::BODY)
                .with_color(c);
            whorl_section(p, &g, w, v)
        })
        .collect::<Result<_, Invalid>>()?;
    out.push((
        "fig-10.5-uncontrolled".into(),
        up(Node::blend(sections.clone()))?,
    ));
    out.push((
        "fig-10.5-controlled".into(),
        up(body_from_sections(sections)?)?,
    ));

    // Figure 10.6: the generating surface (one instance, placed by P at the last section's
    // end, so that it shares the whorl's frame) and its whorl.
    let g = generating_surface(p)?;
    let spiral = p.spiral();
    out.push((
        "fig-10.6-generating-surface".into(),
        up(spiral.place(g.clone(), section_angle(p, last_w, last_v, p.g_count))?)?,
    ));
    let last_whorl: Vec<Node> = (1..=p.v_count)
        .map(|v| whorl_section(p, &g, last_w, v))
        .collect::<Result<_, _>>()?;
    out.push((
        "fig-10.6-whorl".into(),
        up(body_from_sections(last_whorl)?)?,
    ));

    // Figures 10.7 and 10.8: varix and bump stages, blended with the last section, made of
    // B_g's point alone (the canal has nothing to do with either step, and without it the
    // frame holds the varix and the bumps large enough to read).
    let section = whorl_section(p, &b_point(p)?, last_w, last_v)?;
    for (name, stage) in [
        ("spines", VarixStage::Spines),
        ("ridge", VarixStage::Ridge),
        ("final", VarixStage::Final),
    ] {
        let vx = p.spiral().place(
            varix_base_staged(p, last_w, stage)?,
            varix_angle(p, last_w, last_v),
        )?;
        out.push((
            format!("fig-10.7-{name}"),
            up(Node::blend(vec![section.clone(), vx]))?,
        ));
    }

    // Figure 10.8: bump stages.
    for (name, stage) in [
        ("plain", BumpStage::Plain),
        ("shaped", BumpStage::Shaped),
        ("final", BumpStage::Final),
    ] {
        let mut terms = vec![section.clone()];
        terms.extend(bump_section_staged(p, seed, last_w, last_v, stage)?);
        out.push((format!("fig-10.8-{name}"), up(Node::blend(terms))?));
    }

    // Figure 10.9: axial rows on the last whorl, straight and bent.
    for (name, bent) in [("straight", false), ("bent", true)] {
        let whorl: Vec<Node> = (1..=p.v_count)
            .map(|v| whorl_section(p, &g, last_w, v))
            .collect::<Result<_, _>>()?;
        let mut terms = vec![body_from_sections(whorl)?];
        for v in 1..=p.v_count {
            terms.extend(axial_row(p, seed, v, bent)?);
        }
        out.push((format!("fig-10.9-{name}"), up(Node::blend(terms))?));
    }

    // Figure 10.10: the aperture's generating surface, its whorl, the aperture.
    out.push((
        "fig-10.10-generating-surface".into(),
        up(spiral.place(aperture_generating_surface(p)?, end_angle(p))?)?,
    ));
    out.push(("fig-10.10-apwhorl".into(), up(aperture_whorl(p)?)?));
    out.push(("fig-10.10-aperture".into(), up(aperture(p)?)?));

    // Figure 10.11: the opening cut in the last whorl (its three sections, so the opening
    // shows as the last third of it), then with the inside wall.
    let last_sections: Vec<Node> = (1..=p.v_count)
        .map(|v| vb_whorl(p, seed, last_w, v))
        .collect::<Result<_, _>>()?;
    let opened = body_with_opening(p, body_from_sections(last_sections)?)?;
    out.push(("fig-10.11-opening".into(), up(opened.clone())?));
    let walled = match inside_wall(p)? {
        Some(w) => Node::union(vec![opened, w]),
        None => opened,
    };
    out.push(("fig-10.11-inside-wall".into(), up(walled)?));

    let hollow = MurexParams {
        wall: p.wall.or(Some(FIGURE_WALL)),
        ..p.clone()
    };
    out.push((SECTION_PANEL.into(), murex(&hollow, seed)?));

    out.push(("murex".into(), murex(p, seed)?));
    Ok(out)
}

/// The set-up of figure 10.2, the hollow murex to be cut along its axis.
pub const SECTION_PANEL: &str = "fig-10.2-section";

/// The wall thickness of figure 10.2's shell when `wall` is unset (model units).
pub const FIGURE_WALL: f64 = 0.04;
