//! The `gaitpred` command line.

use clap::{Parser, Subcommand};
use gaitpred::model::paper_model;
use gaitpred::report::ModelReport;
use std::process::ExitCode;

/// Predict human gait from a muscle-driven model (Wang et al.; van den Bogert's gait2d).
#[derive(Parser)]
#[command(name = "gaitpred", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the built-in model: segments (mass, length, CM, inertia), total mass, the 16 muscles
    /// with Table 2 parameters, standing muscle-tendon lengths and moment arms, contact points.
    Model {
        /// Print JSON instead of tables.
        #[arg(long)]
        json: bool,
        /// Gravity: `earth` (9.81), `moon` (1.62), `mars` (3.71) or a number in m/s^2.
        #[arg(long, default_value = "earth", allow_hyphen_values = true)]
        gravity: String,
    },
}

/// Parses a gravity option: a named body or a finite, non-negative number (m/s^2).
fn parse_gravity(s: &str) -> Result<f64, String> {
    match s.to_ascii_lowercase().as_str() {
        "earth" => Ok(lowlimb_dyn::EARTH_GRAVITY),
        "moon" => Ok(lowlimb_dyn::MOON_GRAVITY),
        "mars" => Ok(lowlimb_dyn::MARS_GRAVITY),
        other => match other.parse::<f64>() {
            Ok(g) if g.is_finite() && g >= 0.0 => Ok(g),
            _ => Err(format!(
                "--gravity: expected earth, moon, mars or a non-negative number in m/s^2, got '{s}'"
            )),
        },
    }
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Model { json, gravity } => {
            let g = parse_gravity(&gravity)?;
            let model = paper_model(g).map_err(|e| e.to_string())?;
            let report = ModelReport::new(&model);
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?
                );
            } else {
                print!("{}", report.to_text());
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
