//! One impact run: the scene of a job, the run with metrics at every output, and the figure
//! snapshot (the mid-plane slice inside the speed's window; the last good state of a failed run).

use super::*;

impl Failure {
    pub(super) fn setup(message: String) -> Self {
        Self {
            step: None,
            time: None,
            particle: None,
            cause: message.clone(),
            message,
        }
    }
    pub(super) fn solver(e: &SimulationError) -> Self {
        Self {
            step: Some(e.step),
            time: Some(e.time),
            // The solver reports u32::MAX when no single particle is at fault.
            particle: (e.particle != u32::MAX).then_some(e.particle),
            cause: e.cause.to_string(),
            message: format!(
                "solver: step {}, t = {} us, {}{}",
                e.step,
                fmt_num(e.time * 1e6),
                match e.particle {
                    u32::MAX => String::new(),
                    p => format!("particle {p}: "),
                },
                e.cause
            ),
        }
    }
}

/// The scene of a job, from the case file.
fn scene_of(job: &Job) -> Result<Scene, String> {
    let (text, name) = match (job.speed.v, job.dim) {
        (800, 3) => (CASE_800_3D, "cylinder-impact-800-3d-tensor.toml"),
        (_, 3) => (CASE_200_3D, "cylinder-impact-200-3d-tensor.toml"),
        (800, _) => (CASE_800, "cylinder-impact-800-2d-tensor.toml"),
        _ => (CASE_200, "cylinder-impact-200-2d-tensor.toml"),
    };
    let mut s = Scene::from_toml_str(text, name).map_err(|e| e.to_string())?;
    let dx = job.dx();
    s.discretisation.dx = dx;
    s.discretisation.smoothing = job.smoothing;
    s.discretisation.correction = job.correction;
    s.hourglass = job.hourglass;
    s.time.end = *job.speed.outputs.last().unwrap_or(&job.speed.fig_t);
    s.time.output_times = job.speed.outputs.clone();
    s.time.output_every = None;
    let mat = material::preset(job.preset).ok_or_else(|| format!("no preset {}", job.preset))?;
    s.materials[0].preset = Some(job.preset.to_owned());
    s.materials[0].material = mat;
    let rows = (SUBSTRATE_THICKNESS / dx).round().max(1.0);
    // The plate's lattice continues the bar's: the bar (76 um = N dx wide, from -38 um) has its
    // cell centres at integer multiples of dx for odd N and at half-integers for even N; a
    // plate of 2 cols (+ 1 for odd N) cells from -half-width has the same. (With an even cell
    // count for odd N the plate's columns would sit half a spacing off the bar's, a lattice
    // defect along the interface.)
    let odd = if job.n % 2 == 1 { 0.5 } else { 0.0 };
    let cols = (job.substrate_half_width() / dx - odd).ceil() + odd;
    s.bodies[1].shapes = vec![if job.dim == 3 {
        Shape::Box {
            min: vec![-cols * dx, -cols * dx, -rows * dx],
            max: vec![cols * dx, cols * dx, 0.0],
        }
    } else {
        Shape::Box {
            min: vec![-cols * dx, -rows * dx],
            max: vec![cols * dx, 0.0],
        }
    }];
    s.validate().map_err(|e| e.to_string())?;
    Ok(s)
}

/// The plotting window around the impact (m): lateral (x), axial ranges.
pub(super) fn window(speed: u32) -> ((f64, f64), (f64, f64)) {
    if speed == 800 {
        ((-150e-6, 150e-6), (-70e-6, 200e-6))
    } else {
        ((-120e-6, 120e-6), (-70e-6, 200e-6))
    }
}

pub(super) fn run_job(job: &Job) -> Outcome {
    if job.dim == 3 {
        run_dim::<3>(job)
    } else {
        run_dim::<2>(job)
    }
}

/// Is particle position `x` inside the figure's window (lateral `x`, axial coordinate)?
fn in_window<const D: usize>(x: &Vect<D>, job: &Job) -> bool {
    let ((wx0, wx1), (wy0, wy1)) = window(job.speed.v);
    let (a, z) = (x[0], x[D - 1]);
    a >= wx0 && a <= wx1 && z >= wy0 && z <= wy1
}

/// The mid-plane slice of a 3D run, by particle id: the particles that *started* in the
/// lattice layer of the second lateral coordinate nearest to `y = 0` from above (`y = 0` for
/// odd `N`, `dx/2` for even `N`; the same layer in both bodies). A Lagrangian slice, so the
/// figure shows the same material plane at every time. In 2D every particle is in it.
fn slice_by_id<const D: usize>(x0_by_id: &[Vect<D>], dx: f64, n: usize) -> Vec<bool> {
    if D < 3 {
        return vec![true; x0_by_id.len()];
    }
    let yc = if n % 2 == 1 { 0.0 } else { 0.5 * dx };
    x0_by_id.iter().map(|x| (x[1] - yc).abs() < 0.25 * dx).collect()
}

/// The figure snapshot of state `st`: the particles of the mid-plane slice inside the speed's
/// window, positions in um, pressure in GPa (NaN without `pressure`).
fn snapshot_of<const D: usize>(
    st: &State<D>,
    pressure: Option<&[f64]>,
    in_slice: &[bool],
    job: &Job,
) -> Snapshot {
    let p = &st.particles;
    let mut snap = Snapshot {
        t: st.t,
        dim: D,
        ..Default::default()
    };
    for i in 0..p.len() {
        if in_slice[p.id[i] as usize] && in_window(&p.x[i], job) {
            snap.xy.push((p.x[i][0] * 1e6, p.x[i][D - 1] * 1e6));
            snap.body.push(f64::from(p.body[i]));
            snap.eps_p.push(st.eps_p(i));
            let pi = pressure.map_or(f64::NAN, |pr| pr.get(i).copied().unwrap_or(0.0));
            snap.pressure.push(pi * 1e-9);
        }
    }
    snap
}

fn run_dim<const D: usize>(job: &Job) -> Outcome {
    let mut out = Outcome {
        job: job.clone(),
        particles: 0,
        samples: Vec::new(),
        snapshot: None,
        wall: 0.0,
        steps: 0,
        error: None,
    };
    let start = Instant::now();
    let scene = match scene_of(job) {
        Ok(s) => s,
        Err(e) => {
            out.error = Some(Failure::setup(format!("scene: {e}")));
            return out;
        }
    };
    // The scene's own mapping, so the hourglass option goes the way a case file's would.
    let config = solver_config(&scene);
    let (mut solver, init) = match build_solver::<D>(&scene, config) {
        Ok(x) => x,
        Err(RunError::Simulation(e)) => {
            out.error = Some(Failure::solver(&e));
            return out;
        }
        Err(e) => {
            out.error = Some(Failure::setup(format!("setup: {e}")));
            return out;
        }
    };
    // The last good state is kept: a run that fails before the figure time still gets a panel.
    out.particles = solver.len();
    let p0 = &init.particles;
    let mut x0_by_id = vec![Vect::<D>::zeros(); p0.len()];
    for i in 0..p0.len() {
        x0_by_id[p0.id[i] as usize] = p0.x[i];
    }
    let in_slice = slice_by_id(&x0_by_id, job.dx(), job.n);
    let d0 = solver.diagnostics();
    let nbr0 = d0.neighbours_mean;
    let geo = ImpactGeometry::<D> {
        bar: 0,
        substrate: Some(1),
        lateral_centre: [0.0, 0.0],
        target_top: 0.0,
        dx: job.dx(),
        bar_radius: BAR_RADIUS,
    };
    let mut times = vec![0.0];
    times.extend(job.speed.outputs.iter().copied());
    for &t in &times {
        if t > 0.0 {
            if let Err(e) = solver.advance_to(t, |_| {}) {
                out.error = Some(Failure::solver(&e));
                break;
            }
        }
        let p = &solver.state.particles;
        let aspect: Vec<f64> = p.g.iter().map(smoothing::aspect_ratio).collect();
        let m = impact_metrics(
            &p.x,
            &p.id,
            &p.body,
            &x0_by_id,
            solver.pressure(),
            &aspect,
            solver.neighbours(),
            nbr0,
            &geo,
        );
        let d = solver.diagnostics();
        out.samples.push(Sample {
            t,
            m,
            energy_err: EnergyNorm::InitialKinetic.rel_err(&d, &d0),
            steps: solver.state.step,
            wall: start.elapsed().as_secs_f64(),
            eps_p_max: d.eps_p_max,
        });
        if (t - job.speed.fig_t).abs() <= 1e-9 * t.max(1e-12) {
            let mut snap = snapshot_of(&solver.state, Some(solver.pressure()), &in_slice, job);
            snap.t = t;
            out.snapshot = Some(snap);
        }
    }
    if out.error.is_some() && out.snapshot.is_none() {
        if let Some(good) = solver.last_good() {
            let mut snap = snapshot_of(good, None, &in_slice, job);
            snap.last_good = true;
            out.snapshot = Some(snap);
        }
    }
    out.wall = start.elapsed().as_secs_f64();
    out.steps = solver.state.step;
    out
}
