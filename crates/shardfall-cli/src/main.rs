//! `shardfall`: generate fracture patterns, repair and fracture meshes, dig craters,
//! inspect files, run the demo.
//!
//! Exit codes: 0 on success, 2 for bad usage or bad input (unreadable or malformed files,
//! invalid meshes or patterns, absurd parameters), 1 for anything else. Errors print
//! their whole chain, `error: ...` then one `  caused by: ...` line per cause.

mod args;
mod crater;
mod demo;
mod fracture;
mod inspect;
mod pattern;
mod prepare;
mod progress;
mod report;
mod simulate;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Run-time destruction of environment meshes: exact Voronoi fracture.
#[derive(Parser, Debug)]
#[command(name = "shardfall", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Generate a fracture pattern and save it as JSON.
    Pattern(pattern::PatternArgs),
    /// Fracture a closed mesh with a pattern placed at an impact point.
    Fracture(fracture::FractureArgs),
    /// Repair open, broken and non-manifold meshes (weld, clean, orient, fill holes).
    Prepare(prepare::PrepareArgs),
    /// Dig a crater into ground meshes (every node) or a heightfield (.png + .json).
    Crater(crater::CraterArgs),
    /// Describe a mesh file (per node) or a pattern file (.json).
    Inspect(inspect::InspectArgs),
    /// Run the built-in scene under a scripted sequence of blasts (animated glb + report).
    Demo(demo::DemoArgs),
    /// Run a scenario of blasts on a scene with physics (animated glb + report).
    Simulate(simulate::SimulateArgs),
}

/// An error in what the user asked for (as opposed to a failure while doing it).
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // Help and version go to stdout with code 0; usage errors exit 2.
        Err(e) => e.exit(),
    };
    let result = match cli.command {
        Command::Pattern(a) => pattern::run(&a),
        Command::Fracture(a) => fracture::run(&a),
        Command::Prepare(a) => prepare::run(&a),
        Command::Crater(a) => crater::run(&a),
        Command::Inspect(a) => inspect::run(&a),
        Command::Demo(a) => demo::run(&a),
        Command::Simulate(a) => simulate::run(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("{}", error_chain(&err));
            ExitCode::from(exit_code(&err))
        }
    }
}

/// `error: top` and one `  caused by:` line per source. A cause whose text the previous
/// line already ends with (thiserror's `{0}` wrappers) is not repeated.
fn error_chain(err: &anyhow::Error) -> String {
    let mut out = format!("error: {err}");
    let mut last = err.to_string();
    for cause in err.chain().skip(1) {
        let text = cause.to_string();
        if !last.ends_with(&text) {
            out.push_str(&format!("\n  caused by: {text}"));
        }
        last = text;
    }
    out
}

/// 2 when any error in the chain is about the input or the request, else 1.
fn exit_code(err: &anyhow::Error) -> u8 {
    use shardfall::clip::FractureError;
    let bad_input = err.chain().any(|e| {
        e.is::<UsageError>()
            || e.is::<shardfall::mesh::io::IoError>()
            || e.is::<shardfall::mesh::MeshError>()
            || e.is::<shardfall::pattern::PatternError>()
            || e.is::<shardfall::repair::RepairError>()
            || e.is::<shardfall::terrain::CraterError>()
            || e.is::<shardfall::scene::SceneError>()
            || e.is::<shardfall::blast::ScenarioError>()
            || e.downcast_ref::<shardfall::object::ObjectError>()
                .is_some_and(|o| {
                    !matches!(
                        o,
                        shardfall::object::ObjectError::Fracture {
                            source: FractureError::Internal(_),
                            ..
                        }
                    )
                })
            || e.downcast_ref::<FractureError>()
                .is_some_and(|f| !matches!(f, FractureError::Internal(_)))
    });
    if bad_input {
        2
    } else {
        1
    }
}
