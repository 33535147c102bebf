//! `tremor-mpc model eval|info|draw|workspace`: inspect a wrist model.

use crate::args::parse_vector;
use crate::draw::pose_svg;
use anyhow::{Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use exo_models::workspace::{scan, WorkspaceReport};
use exo_models::{
    Bounds, Evaluation, ForearmModel, PoseFrame, ReducedWrist, TaweModel, TaweParams, WristModel,
    WristStateLimits,
};
use multibody::{Constraints, Plant};
use nalgebra::{Complex, Matrix2, Vector2, Vector4};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Which wrist model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelKind {
    /// Forearm and hand only (the paper's section 4.1): coordinates RUD, FE, SP.
    Forearm,
    /// Forearm, hand and the TAWE exoskeleton (section 4.2): RUD, FE, SP, w1..w6.
    Tawe,
}

/// Which parameter set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ParamSet {
    /// The authors' simulation set `ppValSim`.
    Simulation,
    /// The authors' controller set `ppValCtrlNoWKI` (massless hand, no damping).
    Controller,
}

/// `tremor-mpc model ...` subcommands.
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Evaluate the reduced model at a state and print JSON
    /// {"model","q","qd","M","bias","B","B_h","qdd","constraint_residual"}
    /// (convention M qdd + bias = B u + B_h h; angles in rad, torques in N m).
    Eval(EvalArgs),
    /// Print a readable summary: parameters, M and gravity bias at the origin, equilibrium,
    /// linearised eigenvalues, torque maps and limits.
    Info(ModelArgs),
    /// Draw the pose at RUD,FE (rad) as an SVG (two orthographic views).
    Draw(DrawArgs),
    /// Scan the (RUD, FE) range for where the dependent coordinates can be projected and how
    /// well conditioned the closed chain is.
    Workspace(WorkspaceArgs),
}

/// Model selection shared by the subcommands.
#[derive(Debug, Args)]
pub struct ModelArgs {
    /// The wrist model.
    #[arg(long, value_enum, default_value = "forearm")]
    model: ModelKind,
    /// The parameter set.
    #[arg(long, value_enum, default_value = "simulation")]
    params: ParamSet,
}

/// Arguments of `model eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// State RUD,FE,dRUD,dFE [rad, rad/s].
    #[arg(long, allow_hyphen_values = true)]
    state: String,
    /// Device torques u1,u2 [N m] (forearm: u_RUD,u_FE; tawe: u21,u22).
    #[arg(long, allow_hyphen_values = true, default_value = "0,0")]
    input: String,
    /// Human torques h1,h2 at RUD, FE [N m].
    #[arg(long, allow_hyphen_values = true, default_value = "0,0")]
    human: String,
}

/// Arguments of `model draw`.
#[derive(Debug, Args)]
pub struct DrawArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Wrist angles RUD,FE (rad).
    #[arg(long, allow_hyphen_values = true, default_value = "0,0")]
    state: String,
    /// Output SVG file.
    #[arg(long, default_value = "pose.svg")]
    out: PathBuf,
    /// Also draw the hand's virtual load points (the tetrahedron markers).
    #[arg(long)]
    markers: bool,
}

/// Arguments of `model workspace`.
#[derive(Debug, Args)]
pub struct WorkspaceArgs {
    #[command(flatten)]
    model: ModelArgs,
    /// Grid points per axis.
    #[arg(long, default_value_t = 25)]
    grid: usize,
    /// How far beyond the paper's limits to scan (rad).
    #[arg(long, default_value_t = 0.2)]
    margin: f64,
}

/// Object-safe view of a wrist model for the CLI's dispatch.
trait WristModelDyn {
    fn name(&self) -> &str;
    fn names(&self) -> &'static [&'static str];
    fn evaluate(&self, x: &Vector4<f64>, u: &Vector2<f64>, h: &Vector2<f64>) -> Result<Evaluation>;
    fn summary(&self) -> Result<String>;
    fn pose(&self, x: &Vector4<f64>) -> Result<Vec<PoseFrame>>;
    fn workspace(&self, rud: Bounds, fe: Bounds, n: usize) -> Result<WorkspaceReport>;
}

impl<C, const NQ: usize, const NF: usize, const NC: usize> WristModelDyn
    for ReducedWrist<C, NQ, NF, NC>
where
    C: Constraints<NQ, NF, NC>,
{
    fn name(&self) -> &str {
        Plant::name(self)
    }
    fn names(&self) -> &'static [&'static str] {
        self.coordinate_names()
    }
    fn evaluate(&self, x: &Vector4<f64>, u: &Vector2<f64>, h: &Vector2<f64>) -> Result<Evaluation> {
        Ok(WristModel::evaluate(self, x, u, h)?)
    }
    fn summary(&self) -> Result<String> {
        summary(self)
    }
    fn pose(&self, x: &Vector4<f64>) -> Result<Vec<PoseFrame>> {
        Ok(ReducedWrist::pose(self, x)?)
    }
    fn workspace(&self, rud: Bounds, fe: Bounds, n: usize) -> Result<WorkspaceReport> {
        Ok(scan(self, rud, fe, n)?)
    }
}

fn build(args: &ModelArgs) -> Result<Box<dyn WristModelDyn>> {
    let params = match args.params {
        ParamSet::Simulation => TaweParams::simulation(),
        ParamSet::Controller => TaweParams::controller(),
    };
    Ok(match args.model {
        ModelKind::Forearm => {
            Box::new(ForearmModel::new(&params).context("building the forearm model")?)
        }
        ModelKind::Tawe => {
            Box::new(TaweModel::new(&params).context("building the forearm + TAWE model")?)
        }
    })
}

/// The first output of `ev` with a non-finite entry, by its JSON key.
fn non_finite(ev: &Evaluation) -> Option<&'static str> {
    let fields: [(&'static str, &[f64]); 8] = [
        ("q", &ev.q),
        ("qd", &ev.qd),
        ("M", ev.mass.as_slice()),
        ("bias", ev.bias.as_slice()),
        ("B", ev.b.as_slice()),
        ("B_h", ev.b_h.as_slice()),
        ("qdd", ev.qdd.as_slice()),
        (
            "constraint_residual",
            std::slice::from_ref(&ev.constraint_residual),
        ),
    ];
    fields
        .into_iter()
        .find(|(_, v)| v.iter().any(|x| !x.is_finite()))
        .map(|(name, _)| name)
}

fn rows(m: &Matrix2<f64>) -> Value {
    json!([[m[(0, 0)], m[(0, 1)]], [m[(1, 0)], m[(1, 1)]]])
}

/// Runs a `model` subcommand.
pub fn run(cmd: ModelCommand) -> Result<()> {
    match cmd {
        ModelCommand::Eval(a) => {
            let x = Vector4::from(parse_vector::<4>("state", &a.state)?);
            let u = Vector2::from(parse_vector::<2>("input", &a.input)?);
            let h = Vector2::from(parse_vector::<2>("human", &a.human)?);
            let model = build(&a.model)?;
            let ev = model.evaluate(&x, &u, &h).with_context(|| {
                format!("evaluating the {} model at state {}", model.name(), a.state)
            })?;
            if let Some(field) = non_finite(&ev) {
                // Blame the state if it alone, without torques, already overflows.
                let zero = Vector2::zeros();
                let state_alone = model
                    .evaluate(&x, &zero, &zero)
                    .map_or(true, |e| non_finite(&e).is_some());
                let arg = if state_alone {
                    format!("--state {}", a.state)
                } else {
                    format!("--input {} / --human {}", a.input, a.human)
                };
                anyhow::bail!(
                    "{arg}: the {} model's `{field}` is not finite there (the values are too \
                     large for its dynamics; the paper's limits are |dRUD|, |dFE| <= {:.2} \
                     rad/s and torques of a few N m)",
                    model.name(),
                    WristStateLimits::paper().rate.max
                );
            }
            let out = json!({
                "model": model.name(),
                "coordinates": model.names(),
                "q": ev.q,
                "qd": ev.qd,
                "M": rows(&ev.mass),
                "bias": [ev.bias[0], ev.bias[1]],
                "B": rows(&ev.b),
                "B_h": rows(&ev.b_h),
                "qdd": [ev.qdd[0], ev.qdd[1]],
                "constraint_residual": ev.constraint_residual,
            });
            println!("{}", serde_json::to_string_pretty(&out)?);
        }
        ModelCommand::Info(a) => print!("{}", build(&a)?.summary()?),
        ModelCommand::Draw(a) => {
            let [rud, fe] = parse_vector::<2>("state", &a.state)?;
            let model = build(&a.model)?;
            let frames = model
                .pose(&Vector4::new(rud, fe, 0.0, 0.0))
                .with_context(|| {
                    format!("posing the {} model at RUD {rud}, FE {fe}", model.name())
                })?;
            let title = format!(
                "{} model, RUD = {rud:+.3} rad, FE = {fe:+.3} rad",
                model.name()
            );
            std::fs::write(&a.out, pose_svg(&title, &frames, a.markers))
                .with_context(|| format!("writing {}", a.out.display()))?;
            eprintln!("wrote {} ({} frames)", a.out.display(), frames.len());
        }
        ModelCommand::Workspace(a) => {
            anyhow::ensure!(
                a.margin.is_finite() && a.margin >= 0.0,
                "--margin must be finite and >= 0 (got {})",
                a.margin
            );
            let model = build(&a.model)?;
            print!("{}", workspace_report(model.as_ref(), a.grid, a.margin)?);
        }
    }
    Ok(())
}

fn workspace_report(model: &dyn WristModelDyn, grid: usize, margin: f64) -> Result<String> {
    let paper = WristStateLimits::paper();
    let cap = exo_models::chain::WRIST_RANGE;
    let widen = |b: Bounds| Bounds::new((b.min - margin).max(-cap), (b.max + margin).min(cap));
    let (rud, fe) = (widen(paper.rud), widen(paper.fe));
    let report = model.workspace(rud, fe, grid)?;
    let inside: Vec<_> = report
        .points
        .iter()
        .filter(|p| paper.rud.contains(p.rud) && paper.fe.contains(p.fe))
        .collect();
    let inside_ok = inside.iter().filter(|p| p.sigma_min.is_some()).count();
    let mut s = String::new();
    writeln!(s, "workspace of the {} model: {grid} x {grid} grid, RUD [{:.2}, {:.2}], FE [{:.2}, {:.2}] rad", model.name(), rud.min, rud.max, fe.min, fe.max)?;
    writeln!(
        s,
        "projection succeeds at {} of {} points ({} of {} inside the paper's limits)",
        report.reachable(),
        report.points.len(),
        inside_ok,
        inside.len()
    )?;
    if let Some(w) = report.worst() {
        writeln!(
            s,
            "closest to singular: sigma_min(J_d) = {:.3e} (condition {:.3e}) at RUD {:+.3}, FE {:+.3} rad",
            w.sigma_min.unwrap_or(f64::NAN),
            w.condition.unwrap_or(f64::NAN),
            w.rud,
            w.fe
        )?;
    }
    writeln!(s, "map (rows FE high to low, columns RUD low to high): '.' regular, '!' sigma_min < 1e-3, 'x' projection failed")?;
    for j in (0..grid).rev() {
        let fe_j = fe.min + (fe.max - fe.min) * j as f64 / (grid - 1) as f64;
        let mut line = format!("FE {fe_j:+.2} ");
        for i in 0..grid {
            let rud_i = rud.min + (rud.max - rud.min) * i as f64 / (grid - 1) as f64;
            let p = report
                .points
                .iter()
                .find(|p| (p.rud - rud_i).abs() < 1e-12 && (p.fe - fe_j).abs() < 1e-12);
            line.push(match p.and_then(|p| p.sigma_min) {
                None => 'x',
                Some(v) if v < 1e-3 => '!',
                Some(_) => '.',
            });
        }
        writeln!(s, "{line}")?;
    }
    Ok(s)
}

fn fmt_m(m: &Matrix2<f64>) -> String {
    format!(
        "[[{:.4e}, {:.4e}], [{:.4e}, {:.4e}]]",
        m[(0, 0)],
        m[(0, 1)],
        m[(1, 0)],
        m[(1, 1)]
    )
}

fn fmt_q(names: &[&str], q: &[f64]) -> String {
    names
        .iter()
        .zip(q)
        .map(|(n, v)| format!("{n} = {v:+.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A readable report of any wrist model.
fn summary<C, const NQ: usize, const NF: usize, const NC: usize>(
    model: &ReducedWrist<C, NQ, NF, NC>,
) -> Result<String>
where
    C: Constraints<NQ, NF, NC>,
{
    let info = model.info()?;
    let p = &info.params;
    let names = info.coordinates;
    let mut s = String::new();
    writeln!(
        s,
        "model: {} ({} coordinates: {}; {} constraints)",
        info.name,
        names.len(),
        names.join(", "),
        info.constraints
    )?;
    writeln!(s, "state x = [RUD, FE, dRUD, dFE] (rad, rad/s); device inputs {:?}, human torques at RUD, FE (N m)", info.inputs)?;
    writeln!(s, "\nparameters")?;
    writeln!(s, "  gravity g = {} m/s^2 (hand: {} m/s^2)", p.g, p.g_hand)?;
    writeln!(
        s,
        "  damping b_h = {} N m s/rad (RUD, FE, SP), b_e = {} N m s/rad (TAWE joints)",
        p.b_h, p.b_e
    )?;
    writeln!(
        s,
        "  hand mass = {} kg, total body mass in the model = {:.3} kg",
        p.hand.mass, info.total_mass
    )?;
    let origin = &info.origin;
    writeln!(s, "\nat the origin (RUD, FE) = (0, 0), at rest")?;
    writeln!(s, "  q: {}", fmt_q(names, &origin.q))?;
    writeln!(s, "  M_red = {} kg m^2", fmt_m(&origin.mass))?;
    writeln!(
        s,
        "  gravity bias = [{:.5}, {:.5}] N m",
        origin.bias[0], origin.bias[1]
    )?;
    writeln!(s, "  B (device -> wrist torque) = {}", fmt_m(&origin.b))?;
    writeln!(
        s,
        "  qdd (no input) = [{:.3}, {:.3}] rad/s^2",
        origin.qdd[0], origin.qdd[1]
    )?;
    writeln!(
        s,
        "  linearised eigenvalues: {}",
        fmt_eig(&info.origin_eigenvalues)
    )?;
    let (eq, at) = info
        .equilibrium
        .clone()
        .context("searching the equilibrium")?;
    writeln!(s, "\nstatic equilibrium with zero input")?;
    writeln!(s, "  q: {}", fmt_q(names, &at.q))?;
    writeln!(s, "  M_red = {} kg m^2", fmt_m(&at.mass))?;
    writeln!(s, "  linearised eigenvalues: {}", fmt_eig(&eq.eigenvalues))?;
    let (limits, state) = (info.torque_limits, info.state_limits);
    writeln!(s, "\nlimits (sign convention: +FE extension, +RUD radial)")?;
    writeln!(
        s,
        "  state: RUD [{}, {}] rad, FE [{}, {}] rad, rates [{:.3}, {:.3}] rad/s",
        state.rud.min, state.rud.max, state.fe.min, state.fe.max, state.rate.min, state.rate.max
    )?;
    writeln!(
        s,
        "  wrist torque: RUD [{}, {}] N m, FE [{}, {}] N m",
        limits.rud.min, limits.rud.max, limits.fe.min, limits.fe.max
    )?;
    writeln!(
        s,
        "  device input that holds the origin against gravity: [{:.4}, {:.4}] N m",
        info.hold_input[0], info.hold_input[1]
    )?;
    Ok(s)
}

fn fmt_eig(ev: &[Complex<f64>]) -> String {
    ev.iter()
        .map(|e| {
            if e.im.abs() < 1e-9 {
                format!("{:.3}", e.re)
            } else {
                format!(
                    "{:.3}{:+.3}i ({:.2} Hz, zeta {:.2})",
                    e.re,
                    e.im,
                    e.im.abs() / std::f64::consts::TAU,
                    -e.re / e.norm()
                )
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
        + " 1/s"
}
