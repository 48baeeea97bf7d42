//! The main body whorl (§10.4.1): the generating surface B_g (eq 10.9), whorl sections
//! (eq 10.7), and the controlled blend of the sections into B_body (eq 10.8, 10.22).

use super::params::MurexParams;
use super::{bump_section, canal_line, color, part, varix};
use crate::blobtree::{Finite, Invalid, Node, Positive, Support, shell_textures};

/// B_point (eq 10.5) of the body: a point at the section centre whose visible radius is
/// `g_point_radius` (1 = the just-touching circle of radius D once placed by P).
pub fn b_point(p: &MurexParams) -> Result<Node, Invalid> {
    Ok(Node::try_point([0.0; 3], p.g_point_radius)?
        .with_part(part::BODY)
        .with_color(color::BODY))
}

/// B_g = f_transf(B_point) + f_transf(f_bend(f_taper(f_transf(B_line)))) (eq 10.9): the
/// point blended with the bent, tapered canal line ([`canal_line`]), in the section frame.
pub fn generating_surface(p: &MurexParams) -> Result<Node, Invalid> {
    Ok(Node::blend(vec![b_point(p)?, canal_line(p, 1.0, 1.0)?]))
}

/// The chapter's section number j = v_count·w + v (1-based; 1..=21) of whorl `w` (0-based)
/// and varix `v` (1-based).
pub fn section_index(p: &MurexParams, w: usize, v: usize) -> usize {
    p.v_count * w + v
}

/// The angle of instance `i` (1..=g_count) of section (w, v): (3w + v − 1)θ_varix + θ_g·i
/// (eq 10.7).
pub fn section_angle(p: &MurexParams, w: usize, v: usize, i: usize) -> f64 {
    section_index(p, w, v).saturating_sub(1) as f64 * p.theta_varix + p.theta_g() * i as f64
}

/// B_whorl_v^w = Σ_{i=1}^{5} P(B, (3w + v − 1)θ_varix + θ_g·i) (eq 10.7) for any generating
/// surface `generator` (B_g in the model; a bare point in figures 10.4–10.5).
pub fn whorl_section(
    p: &MurexParams,
    generator: &Node,
    w: usize,
    v: usize,
) -> Result<Node, Invalid> {
    let s = p.spiral();
    Ok(Node::blend(
        (1..=p.g_count)
            .map(|i| s.place(generator.clone(), section_angle(p, w, v, i)))
            .collect::<Result<_, _>>()?,
    ))
}

/// f_control(L_blendpairs)(L_whorlsections) (eq 10.8): sections listed in spiral order, each
/// group a pair of neighbours {(j − 1, j)} (0-based), so every section blends with its two
/// neighbours only and unions with the rest. One section is itself; none is an error.
pub fn body_from_sections(sections: Vec<Node>) -> Result<Node, Invalid> {
    let n = sections.len();
    if n <= 1 {
        return sections
            .into_iter()
            .next()
            .ok_or_else(|| Invalid("a body needs at least one whorl section".into()));
    }
    let groups = (0..n - 1).map(|k| vec![k, k + 1]).collect();
    Node::try_controlled(groups, sections)
}

/// B_vbwhorl_v^w = f_textG(B_whorl_v^w) + f_textF(B_varix_v^w) + f_textF(B_bumpsection_v^w)
/// (eq 10.22): the section blended with its varix and its bump section, each under its
/// texture of Fig 10.12 when `p.textures` (see [`section_support`]); without textures the
/// parts keep their constant stand-in colours.
pub fn vb_whorl(p: &MurexParams, seed: u64, w: usize, v: usize) -> Result<Node, Invalid> {
    let section = whorl_section(p, &generating_surface(p)?, w, v)?;
    let varix = varix(p, w, v)?;
    let bumps = bump_section(p, seed, w, v)?;
    let terms = if p.textures {
        let t = shell_textures();
        let mut terms = vec![
            section.texture_g(t.body, section_support(p, w, v)?),
            varix.texture_f(t.varix_spines),
        ];
        terms.extend(bumps.map(|b| b.texture_f(t.bumps)));
        terms
    } else {
        let mut terms = vec![section, varix];
        terms.extend(bumps);
        terms
    };
    Ok(Node::blend(terms))
}

/// The support of section (w, v)'s gradient-interpolated texture: the helico-spiral of
/// eq 10.1–10.4 (the section centres' curve, in the chapter frame where sections are
/// placed), searched over the section's own angles widened by half a varix on each side,
/// so u = θ/360° runs continuously along the body whorl and the texture blends with the
/// neighbouring sections' where they blend.
pub fn section_support(p: &MurexParams, w: usize, v: usize) -> Result<Support, Invalid> {
    let j = section_index(p, w, v) as f64;
    let support = Support::HelicoSpiral {
        beta: Finite::try_from(p.beta)?,
        rho: Positive::try_from(p.rho)?,
        r0: Positive::try_from(p.r0)?,
        from: Finite::try_from(((j - 1.5) * p.theta_varix).max(0.0))?,
        to: Finite::try_from((j + 0.5) * p.theta_varix)?,
    };
    support
        .check()
        .map_err(|e| Invalid(format!("the body texture's support: {}", e.0)))?;
    Ok(support)
}

/// B_body (eq 10.22): the controlled blend of the w_count·v_count sections B_vbwhorl in
/// spiral order (eq 10.8's pairing).
pub fn body(p: &MurexParams, seed: u64) -> Result<Node, Invalid> {
    let mut sections = Vec::with_capacity(p.section_count());
    for w in 0..p.w_count {
        for v in 1..=p.v_count {
            sections.push(vb_whorl(p, seed, w, v)?);
        }
    }
    Ok(Node::blend(vec![
        body_from_sections(sections)?,
        protoconch(p)?,
    ]))
}

/// The protoconch, the closed tip of the spire (the helico-spiral's tube never
/// reaches the axis, so without it the spire is open along the axis when seen from above):
/// a ball on the axis at the height of the first instance, as wide as the first instance is
/// far from the axis, and a rod down the axis to one whorl (θ_whorl) further, both blended
/// with the first whorl. Not in the chapter (its photograph shows a closed tip); ours. Body
/// colour (textured with the body texture when `params.textures`).
pub fn protoconch(p: &MurexParams) -> Result<Node, Invalid> {
    let s = p.spiral();
    let t0 = p.theta_g();
    let t1 = t0 + p.v_count as f64 * p.theta_varix;
    let (r0, h0, h1) = (s.radius(t0), s.height(t0), s.height(t1));
    let mark = |n: Node| n.with_part(part::BODY).with_color(color::BODY);
    let tip = Node::blend(vec![
        mark(Node::try_point([0.0, h0, 0.0], r0)?),
        mark(Node::try_segment([0.0, h0, 0.0], [0.0, h1, 0.0], 0.6 * r0)?),
    ]);
    Ok(if p.textures {
        tip.texture_f(shell_textures().body)
    } else {
        tip
    })
}
