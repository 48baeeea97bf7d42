//! The anchor's own checks: the Fidget expression is Whorl's function, and both meshers
//! enclose the analytic volume of a single ball.

use whorl_anchor::{
    balls, check_agreement, fidget_run, fidget_shape, fidget_stats, pool, whorl_helix, whorl_run,
    whorl_stats,
};

#[test]
fn fidget_expression_is_whorls_field() {
    let model = whorl_helix(200).unwrap();
    let b = balls(&model).unwrap();
    assert_eq!(b.len(), 200);
    let shape = fidget_shape(&b).unwrap();
    let a = check_agreement(&model, &b, &shape, 4000).unwrap();
    assert_eq!(a.points, 4000);
    assert!(a.nonzero > 1500, "too few points inside a support: {a:?}");
    assert!(a.max_abs_diff <= 1e-5, "{a:?}");
    assert!(a.max_scaled_diff <= a.max_abs_diff, "{a:?}");
}

#[test]
fn only_untransformed_wyvill_points_are_taken() {
    let capsule =
        whorl::blobtree::Model::compile(&whorl::models::builtin("capsule").unwrap()).unwrap();
    let e = balls(&capsule).unwrap_err().to_string();
    assert!(e.contains("not a point"), "{e}");
}

#[test]
fn both_meshes_of_one_ball_enclose_its_volume() {
    // helix-1 is one point at t = 0: influence radius R = √(0.0144·0.5), visible radius
    // R·√(1 − 2^(−1/3)) (the 0.5-crossing of (1 − u²)³).
    let r = (0.0144f64 * 0.5).sqrt() * (1.0 - 2f64.powf(-1.0 / 3.0)).sqrt();
    let exact = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let model = whorl_helix(1).unwrap();
    let b = balls(&model).unwrap();
    let shape = fidget_shape(&b).unwrap().try_into().unwrap();
    let fpool = fidget::render::ThreadPool::Custom(pool(2).unwrap());
    let (_, fm) = fidget_run(&shape, 9, &fpool).unwrap();
    let f = fidget_stats(&fm);
    let (_, wm) = whorl_run(&model, 2.0 / 512.0, &pool(2).unwrap()).unwrap();
    let w = whorl_stats(&wm);
    for (who, v) in [("fidget", f.volume), ("whorl", w.volume)] {
        assert!(
            (v / exact - 1.0).abs() < 0.02,
            "{who}: volume {v}, exact {exact}"
        );
    }
    assert!(
        f.volume > 0.0 && w.volume > 0.0,
        "both meshes are wound outward"
    );
}
