//! `biped centring-table`: the hand-made table of [`learner::centring`]
//! for any configuration, saved as a Q-table file, so that `biped probe`,
//! `biped eval` and `biped render` measure what a design allows before
//! anything is learned on it.

use crate::train::{scenario_for, ParamArgs};
use anyhow::Result;
use learner::centring::centring_table;
use learner::qfile::QFile;
use std::path::PathBuf;

/// Options of `biped centring-table`.
#[derive(clap::Args)]
pub struct CentringArgs {
    /// The Q-table file to write.
    #[arg(long)]
    out: PathBuf,
    /// The design: scenario, terrain, gait, grain, robot (the learning
    /// parameters are recorded in the file but not used).
    #[command(flatten)]
    params: ParamArgs,
}

/// `biped centring-table`.
pub fn centring(args: &CentringArgs) -> Result<()> {
    let config = args.params.resolve()?;
    let task = scenario_for(&config)?;
    let table = centring_table(&task);
    QFile::new(&table, &task.encoder(), &config, 0, 0).save(&args.out)?;
    let out = args.out.display();
    println!(
        "wrote the centring table of this {} design to {out}; measure it with `biped lab probe --q {out}` or `biped eval --q {out}`",
        config.scenario
    );
    Ok(())
}
