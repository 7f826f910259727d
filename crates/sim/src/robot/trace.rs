//! Snapshots of a run, for filming it, and the state for comparing runs.

use super::*;

/// One recorded instant of a simulation: enough to draw it again.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// Simulated time (s).
    pub time: f64,
    /// Joint positions (MuJoCo's `qpos`).
    pub qpos: Vec<f64>,
    /// The filtered force sensors, as [`Robot::forces`] gave them (N).
    pub forces: [f64; 8],
}

/// Snapshots taken every `every` physics steps.
#[derive(Clone, Debug)]
pub(super) struct Trace {
    pub(super) every: usize,
    pub(super) steps: usize,
    pub(super) snapshots: Vec<Snapshot>,
}

impl Robot {
    /// From now on, keeps a [`Snapshot`] every `every_steps` physics steps
    /// (for filming a run whose steps someone else drives, e.g. a walk).
    pub fn start_trace(&mut self, every_steps: usize) {
        self.trace = Some(Trace {
            every: every_steps.max(1),
            steps: 0,
            snapshots: Vec::new(),
        });
    }

    /// How many snapshots [`Robot::start_trace`] has kept so far.
    pub fn trace_len(&self) -> usize {
        self.trace.as_ref().map_or(0, |t| t.snapshots.len())
    }

    /// The snapshots kept since [`Robot::start_trace`]; stops keeping them.
    pub fn take_trace(&mut self) -> Vec<Snapshot> {
        self.trace.take().map_or_else(Vec::new, |t| t.snapshots)
    }

    /// Puts the robot where `snapshot` was, for drawing: positions,
    /// kinematics and the force readings (velocities are zeroed; not for
    /// simulating on).
    pub fn show(&mut self, snapshot: &Snapshot) {
        self.data.qpos_mut().copy_from_slice(&snapshot.qpos);
        self.data.qvel_mut().fill(0.0);
        self.data.forward();
        self.history.fill(snapshot.forces);
    }

    /// Positions and velocities, for comparing runs bit for bit.
    pub fn state(&self) -> (Vec<f64>, Vec<f64>) {
        (self.data.qpos().to_vec(), self.data.qvel().to_vec())
    }
}
