//! `biped`: the application. A simulated Bioloid humanoid that learns to
//! balance by Q-learning on its ZMP, in MuJoCo.
#![forbid(unsafe_code)]

mod centring;
mod cli;
mod commands;
mod compare;
mod hardware_cli;
mod parity;
mod plots;
mod probe;
mod render;
mod reproduce;
mod robustness;
mod slurm;
mod study;
mod summary;
mod train;
mod verdicts;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// Every `models/*.xml` file, embedded by `build.rs`.
mod embedded {
    include!(concat!(env!("OUT_DIR"), "/models.rs"));
}

#[derive(Parser)]
#[command(
    name = "biped",
    version,
    about = "A simulated Bioloid humanoid balancing by Q-learning on its ZMP (MuJoCo)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The robot and the simulation: joints, sensors, mass, sizes, timing.
    Info(cli::SceneArgs),
    /// Hold the home posture and check the force sensors and the ZMP.
    Stand(commands::StandArgs),
    /// Measure the ZMP shift of each of the 24 joint actions (the paper's Figure 6).
    Calibrate(commands::CalibrateArgs),
    /// Physics steps per second of the training loop against a bare `mj_step` loop.
    Bench(commands::BenchArgs),
    /// Film the robot headless (MuJoCo's renderer on EGL) into an MP4, a GIF or PNG frames.
    Render(render::RenderArgs),
    /// Learn by Q-learning over many seeds; write the tables, metrics and figures.
    Train(Box<train::TrainArgs>),
    /// Run a saved Q-table greedily against a random policy on the same starts.
    Eval(train::EvalArgs),
    /// The research instruments: the single-action probe, the centring table, the learner comparison, robustness and parity.
    #[command(subcommand)]
    Lab(Lab),
    /// Run every simulation experiment of the paper and write a report against its numbers.
    Reproduce(reproduce::ReproduceArgs),
    /// Walking trainings over many terrains, from scratch and from one
    /// terrain's tables, on this machine or as Slurm job arrays; a report
    /// comparing them.
    Study(Box<study::StudyArgs>),
    /// The real robot: ping, read or turn off its servos, calibrate its foot sensors, hold a posture.
    Robot(hardware_cli::RobotArgs),
    /// Serve the simulated robot on two pseudo-terminals (servo bus and foot sensors) for the hardware path.
    Emulate(hardware_cli::EmulateArgs),
}

/// `biped lab`: the instruments a learner or a design is studied with
/// (docs/LAB.md).
#[derive(Subcommand)]
enum Lab {
    /// How often one action other than a table's own leads to a fall (the single-action tolerance test).
    Probe(probe::ProbeArgs),
    /// Write a hand-made table that steers the ZMP straight at each ideal point, for judging a design by `probe` and `eval`.
    CentringTable(Box<centring::CentringArgs>),
    /// Walking learners side by side on the same seeds and gait: learning curves, stability, tolerance, grain, pace and cost.
    Compare(Box<compare::CompareArgs>),
    /// A table on robots unlike its model (masses, friction, sensors, servo play, latency, tilt): falls, distance and stay per cell, and a heat map.
    Robustness(Box<robustness::RobustnessArgs>),
    /// A walking table in simulation and through the hardware path on emulated robots, at several speeds: no fall and the same gait estimate of the distance, or not.
    Parity(Box<parity::ParityArgs>),
}

fn main() {
    let cli = Cli::parse();
    let result: Result<()> = match cli.command {
        Command::Info(args) => commands::info(&args),
        Command::Stand(args) => commands::stand(&args),
        Command::Calibrate(args) => commands::calibrate(&args),
        Command::Bench(args) => commands::bench(&args),
        Command::Train(args) => train::train(&args),
        Command::Eval(args) => train::eval(&args),
        Command::Lab(Lab::Probe(args)) => probe::probe(&args),
        Command::Lab(Lab::CentringTable(args)) => centring::centring(&args),
        Command::Lab(Lab::Compare(args)) => compare::compare(&args),
        Command::Lab(Lab::Robustness(args)) => robustness::robustness(&args),
        Command::Lab(Lab::Parity(args)) => parity::parity(&args),
        Command::Reproduce(args) => reproduce::reproduce(&args),
        Command::Study(args) => study::study(&args),
        Command::Robot(args) => hardware_cli::robot(&args),
        Command::Emulate(args) => hardware_cli::emulate(&args),
        Command::Render(args) => render::render(&args),
    };
    if let Err(error) = result {
        eprintln!("error: {error:#}");
        std::process::exit(1);
    }
}
