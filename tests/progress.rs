//! Progress reports of the long stages: a counting sink sees every stage of a build (with
//! its write), a mesh and a render start and reach its length, and reporting changes no output byte.

use std::sync::Mutex;

use whorl::pipeline::{BuildOptions, ModelSpec, VdbOptions, prepare};
use whorl::progress::Progress;

/// Records each stage as (name, length, units reported) and checks the calls' nesting.
#[derive(Default)]
struct Counting {
    stages: Mutex<Vec<(&'static str, u64, u64, bool)>>,
}

impl Progress for Counting {
    fn start(&self, stage: &'static str, len: u64) {
        let mut s = self.stages.lock().unwrap();
        assert!(
            s.last().is_none_or(|l| l.3),
            "{stage} started before the previous stage finished"
        );
        s.push((stage, len, 0, false));
    }

    fn inc(&self, n: u64) {
        let mut s = self.stages.lock().unwrap();
        let last = s.last_mut().expect("inc before any start");
        assert!(!last.3, "inc after finish");
        last.2 += n;
    }

    fn finish(&self) {
        let mut s = self.stages.lock().unwrap();
        s.last_mut().expect("finish before any start").3 = true;
    }
}

impl Counting {
    /// The stages seen, each checked to have reached its length and finished.
    fn reached(&self) -> Vec<(&'static str, u64)> {
        let s = self.stages.lock().unwrap();
        for &(name, len, done, finished) in s.iter() {
            assert_eq!(done, len, "{name}: {done} of {len} units reported");
            assert!(finished, "{name} never finished");
        }
        s.iter().map(|&(name, len, ..)| (name, len)).collect()
    }
}

#[test]
fn a_build_reports_every_stage_to_its_length_and_the_same_bytes() {
    let spec = ModelSpec::builtin("helix-200");
    // 300 voxels across: several 128³ cells and blocks, a unit each.
    let opts = BuildOptions::at_resolution(300);
    let dir = tempfile::tempdir().unwrap();
    let (quiet, counted) = (dir.path().join("quiet.vdb"), dir.path().join("counted.vdb"));
    prepare(&spec, &opts)
        .unwrap()
        .write_vdb(&quiet, &VdbOptions::default(), &mut |_, _| {})
        .unwrap();
    let sink = Counting::default();
    let (_, built) = prepare(&spec, &opts)
        .unwrap()
        .write_vdb_with(&counted, &VdbOptions::default(), &mut |_, _| {}, &sink)
        .unwrap();
    let stages = sink.reached();
    let names: Vec<&str> = stages.iter().map(|s| s.0).collect();
    assert_eq!(names, ["sample", "level set", "write"]);
    assert!(stages.iter().all(|s| s.1 > 1), "{stages:?}");
    assert_eq!(
        std::fs::read(&quiet).unwrap(),
        std::fs::read(&counted).unwrap(),
        "reporting progress changed the file"
    );

    // Mesh and render of the built level set.
    let ls = built.expect("an untiled build").into_level_set();
    let sink = Counting::default();
    let opts = whorl::mesh::MeshOptions::default();
    let attrs = whorl::mesh::MeshAttributes::ALL;
    let counted = whorl::mesh::extract_level_set_progress(&ls, &opts, attrs, &sink);
    let quiet = whorl::mesh::extract_level_set_with(&ls, &opts, attrs);
    assert_eq!(counted, quiet);
    assert_eq!(sink.reached(), [("mesh", ls.surface().leaf_count() as u64)]);
    let sink = Counting::default();
    let ro = whorl::render::RenderOptions {
        width: 96,
        height: 64,
        ..Default::default()
    };
    let counted = whorl::render::render_with(&ls, &ro, &sink).unwrap();
    let quiet = whorl::render::render(&ls, &ro).unwrap();
    assert_eq!(counted.beauty, quiet.beauty);
    let stages = sink.reached();
    assert_eq!(stages.len(), 1);
    assert_eq!(stages[0].0, "render");
    assert!(stages[0].1 > 1, "{stages:?}");
}
