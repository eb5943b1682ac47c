//! `navrl export`: a trained agent's Q-network as an ONNX model.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::nn::Algo;

/// Arguments of `navrl export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Run directory, checkpoint directory or a checkpoint's agent/learner directory (default: the newest run under --runs).
    #[arg(long, value_name = "RUN_OR_DIR")]
    pub checkpoint: Option<PathBuf>,
    /// Where to write the ONNX model.
    #[arg(long, value_name = "FILE")]
    pub onnx: PathBuf,
    /// Where runs are looked for.
    #[arg(long, value_name = "DIR", default_value = "runs")]
    pub runs: PathBuf,
}

/// Runs `navrl export`.
pub fn run(args: ExportArgs) -> anyhow::Result<()> {
    let target = match &args.checkpoint {
        Some(p) => p.clone(),
        None => {
            let run = crate::train::newest_run(&args.runs)
                .with_context(|| format!("no --checkpoint given and no run with a checkpoint under {}", args.runs.display()))?;
            eprintln!("exporting the newest run: {}", run.display());
            run
        }
    };
    let done = crate::export::export_onnx(&target, &args.onnx)?;
    if let Some(w) = &done.warning {
        eprintln!("{w}");
    }
    let n = &done.net;
    let goal = if n.goal_features > 0 { format!(", goal [batch, {}]", n.goal_features) } else { String::new() };
    let dist = if n.algo == Algo::Rainbow { format!(", distribution [batch, {}, {}]", n.actions, n.atoms) } else { String::new() };
    println!(
        "wrote {} ({} bytes, ONNX opset {}) from {}",
        args.onnx.display(),
        done.bytes,
        crate::export::OPSET,
        done.checkpoint.display()
    );
    println!(
        "{}: inputs depth [batch, {}, {}, {}]{goal}; outputs q_values [batch, {}]{dist}; mean weights (noise off)",
        n.algo.name(),
        n.in_channels,
        n.height,
        n.width,
        n.actions
    );
    println!("preprocessing and metadata: docs/ONNX.md");
    Ok(())
}
