//! `whorl scene MODEL -o OUT.ron`: writes a model as a scene file.

use std::io::Write;

use anyhow::{Context, Result};

use whorl::blobtree::Scene;

/// Options of `whorl scene`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A built-in model name or a .ron scene.
    pub model: String,
    /// The scene file to write.
    #[arg(short, long)]
    pub output: super::OutPath,
}

/// Writes the scene.
pub fn run(a: Args) -> Result<()> {
    super::check_outputs(|o| {
        o.maybe_input("the model", super::model_file(&a.model))
            .output("-o", &a.output, &[]);
    })?;
    let (name, root) = super::model_spec(&a.model)?.tree()?;
    let scene = Scene { name, root };
    let text = scene.to_ron();
    super::ensure_parent(&a.output)?;
    whorl::io::write_atomic(&a.output, |w| w.write_all(text.as_bytes()))
        .with_context(|| format!("cannot write {}", a.output.display()))?;
    eprintln!(
        "wrote {} ({} nodes)",
        a.output.display(),
        scene.root.count()
    );
    Ok(())
}
