//! `whorl models`: the built-in models, one line each.

use anyhow::Result;

/// Prints the list.
pub fn run() -> Result<()> {
    let w = whorl::models::BUILTINS
        .iter()
        .map(|b| b.name.len())
        .max()
        .unwrap_or(0);
    for b in whorl::models::BUILTINS {
        println!("{:w$}  {}", b.name, b.description);
    }
    Ok(())
}
