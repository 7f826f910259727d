//! Replaying a saved table: balancing on one leg, or walking the gait.

use super::{frame_steps, record_to, sink_for, Filmer, RecordOptions, Recording, RenderArgs};
use anyhow::{bail, Result};
use sim::Robot;
use std::ops::ControlFlow;
use std::path::Path;
use std::time::Instant;

/// Films a saved Q-table balancing greedily from start `args.start`, until
/// `args.steps` actions or the stance is lost.
pub(super) fn replay(q: &Path, args: &RenderArgs, options: &RecordOptions) -> Result<Recording> {
    let file = learner::qfile::QFile::load_any(q)?;
    let robot = args.scene.robot_with(file.config.robot.clone())?;
    if file.config.scenario == learner::config::Scenario::Walk {
        return replay_walk(&file, robot, args.steps, &args.out, options);
    }
    let balance = learner::balance::Balance::place(&robot, file.config.grain)?;
    if args.start >= balance.start_count() {
        bail!(
            "--start {}: expected a start posture from 0 to {}",
            args.start,
            balance.start_count() - 1
        );
    }
    let table = file.table();
    let mut robot = balance.start(args.start);
    let options = &RecordOptions {
        ideal: balance.region(),
        ..options.clone()
    };
    record_to(&args.out, &mut robot, args.steps, options, |robot, _| {
        let seen = balance.observe(robot);
        if seen.zmp.is_none() {
            return Ok(ControlFlow::Break(()));
        }
        balance.command(robot, table.own_choice(&seen));
        Ok(ControlFlow::Continue(()))
    })
}

/// Films a walking table greedily on `robot`'s scene for `actions` actions
/// or until it falls: the walk is simulated first, keeping a snapshot per
/// frame, then drawn, each frame with the ideal region of the phase it
/// belongs to (the one the paradigm motion is carrying the gait into).
///
/// # Errors
/// The gait does not start, the simulation or the renderer fails.
pub fn replay_walk(
    file: &learner::qfile::QFile,
    robot: Robot,
    actions: usize,
    out: &Path,
    options: &RecordOptions,
) -> Result<Recording> {
    use learner::episode::Environment;
    // Whichever foot carries the weight: the stance changes every phase.
    let options = &RecordOptions {
        stance: None,
        ..options.clone()
    };
    options.validate()?;
    let started = Instant::now();
    // The walk as the table learned it: its state, reflex and timing too.
    let learner::task::Task::Walk(walk) = learner::task::Task::new(&file.config, &robot)? else {
        bail!("a balance table films with the balance scenario, not a walk");
    };
    let table = file.table();
    let mut episode = walk.episode(false);
    let per_frame = frame_steps(&episode.robot, options);
    let (start_time, first) = (episode.robot.time(), episode.robot.clone());
    episode.robot.start_trace(per_frame);
    let mut seen = episode.observe();
    // From which snapshot on each region is drawn.
    let mut regions = vec![(0, seen.region)];
    let mut taken = 0;
    while taken < actions && seen.zmp.is_some() {
        let reached = episode.act(table.own_choice(&seen))?;
        taken += 1;
        if reached.zmp.is_some() {
            let motion_starts = episode.robot.trace_len();
            seen = episode.advance(&reached)?;
            regions.push((motion_starts, walk.ideal_region(episode.phase())));
        } else {
            seen = reached;
        }
    }
    let trace = episode.robot.take_trace();
    let mut sink = sink_for(out, options)?;
    let mut robot = first;
    let mut filmer = Filmer::new(&robot, options, trace.len() as u64 + 1, started)?;
    filmer.panel.ideal = regions[0].1;
    filmer.film(&robot, start_time, sink.as_mut())?;
    let mut upcoming = regions.iter().peekable();
    for (k, snapshot) in trace.iter().enumerate() {
        robot.show(snapshot);
        while let Some((_, region)) = upcoming.next_if(|(from, _)| *from <= k) {
            filmer.panel.ideal = *region;
        }
        filmer.film(&robot, snapshot.time, sink.as_mut())?;
    }
    let fell = seen.zmp.is_none();
    filmer.finish(sink.as_mut(), taken, episode.robot.time(), fell, None)
}
