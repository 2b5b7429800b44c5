//! `shardfall pattern`: generate a pattern and save it.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use shardfall::pattern::{Material, Pattern};

use crate::args::{self, MaterialArg, PackingArg};

/// Arguments of `shardfall pattern`.
#[derive(Args, Debug)]
pub struct PatternArgs {
    /// Destruction material.
    #[arg(long, value_enum)]
    material: MaterialArg,
    /// Number of cells (concrete: sites; wood: columns).
    #[arg(long, value_parser = args::cells, allow_hyphen_values = true)]
    cells: usize,
    /// Seed of the generator.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// How concrete sites are spread (ignored for wood).
    #[arg(long, value_enum, default_value_t = PackingArg::Uniform)]
    packing: PackingArg,
    /// Where to write the pattern (JSON).
    #[arg(long)]
    out: PathBuf,
}

/// Generates the pattern of `material` with `cells` and `seed`.
pub fn generate(
    material: Material,
    cells: usize,
    seed: u64,
    packing: PackingArg,
) -> anyhow::Result<Pattern> {
    let pattern = match material {
        Material::Concrete => Pattern::concrete(cells, seed, packing.into()),
        Material::Wood => Pattern::wood(cells, seed),
    };
    pattern.with_context(|| {
        format!(
            "cannot generate a {} pattern of {cells} cells (seed {seed})",
            material.name()
        )
    })
}

/// Runs the subcommand.
pub fn run(a: &PatternArgs) -> anyhow::Result<()> {
    let material: Material = a.material.into();
    let pattern = generate(material, a.cells, a.seed, a.packing)?;
    pattern
        .save(&a.out)
        .with_context(|| format!("cannot write {}", a.out.display()))?;
    let planes: usize = pattern.cells.iter().map(|c| c.planes.len()).sum();
    println!(
        "wrote {}: {} pattern, {} cells, {planes} planes, seed {}",
        a.out.display(),
        material.name(),
        pattern.len(),
        a.seed
    );
    Ok(())
}
