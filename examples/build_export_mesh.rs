//! Build a model into a narrow-band level set, export it as a `.vdb` file and a mesh, and
//! mesh the same model by the fast path (no narrow band) for comparison.
//!
//! `cargo run --release --example build_export_mesh [MODEL] [RES] [OUT_DIR]`
//! (defaults: `helix-1000`, 128, the system's temporary folder).

use std::path::PathBuf;

use whorl::pipeline::{self, BuildOptions, FastMeshOptions, ModelSpec, Resolution, VdbOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "helix-1000".to_string());
    let res: u32 = args.next().map_or(Ok(128), |s| s.parse())?;
    let dir = args.next().map_or_else(std::env::temp_dir, PathBuf::from);

    // One spec, one build: a built-in name, a scene path or a `Node` built in code.
    let spec = ModelSpec::builtin(&name);
    let built = pipeline::build(&spec, &BuildOptions::at_resolution(res))?;
    let ls = built.level_set();
    let vdb = dir.join(format!("{name}.vdb"));
    built.write_vdb(&vdb, &VdbOptions::default())?;
    let mesh = whorl::mesh::extract_level_set(ls, &Default::default());
    let ply = dir.join(format!("{name}.ply"));
    whorl::mesh::write(&mesh, &ply)?;
    println!(
        "{name}: voxel size {:.5}, {} active voxels, {} triangles -> {}, {}",
        built.stats.voxel_size,
        built.stats.active_voxels,
        mesh.triangle_count(),
        vdb.display(),
        ply.display()
    );

    // The fast path: the sampled field meshed directly (positions and normals only).
    let fast = FastMeshOptions {
        resolution: Resolution::Voxels(res),
        ..FastMeshOptions::default()
    };
    let (fast_mesh, st) = pipeline::mesh_model(&spec, &fast)?;
    let fast_ply = dir.join(format!("{name}-fast.ply"));
    whorl::mesh::write(&fast_mesh, &fast_ply)?;
    println!(
        "{name} (fast path): {} triangles, {} field evaluations -> {}",
        fast_mesh.triangle_count(),
        st.counters.field_evaluations,
        fast_ply.display()
    );
    Ok(())
}
