//! `tremor-mpc model eval|info`: evaluate a wrist model at a state, or summarise it.

use crate::args::parse_vector;
use anyhow::{Context, Result};
use clap::{Args, Subcommand, ValueEnum};
use exo_models::{equilibrium, ForearmModel, TaweParams, WristModel};
use multibody::Plant;
use nalgebra::{Matrix2, Vector2, Vector4};
use serde_json::{json, Value};
use std::fmt::Write as _;

/// Which wrist model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelKind {
    /// Forearm and hand only (the paper's section 4.1): coordinates RUD, FE, SP.
    Forearm,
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
    /// linearised eigenvalues.
    Info(ModelArgs),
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
    /// Device torques u1,u2 [N m].
    #[arg(long, allow_hyphen_values = true, default_value = "0,0")]
    input: String,
    /// Human torques h1,h2 at RUD, FE [N m].
    #[arg(long, allow_hyphen_values = true, default_value = "0,0")]
    human: String,
}

fn build(args: &ModelArgs) -> Result<Box<dyn WristModelDyn>> {
    let params = match args.params {
        ParamSet::Simulation => TaweParams::simulation(),
        ParamSet::Controller => TaweParams::controller(),
    };
    match args.model {
        ModelKind::Forearm => Ok(Box::new(
            ForearmModel::new(&params).context("building the forearm model")?,
        )),
    }
}

/// Object-safe view of a [`WristModel`] for the CLI's dispatch.
trait WristModelDyn {
    fn name(&self) -> &str;
    fn names(&self) -> &'static [&'static str];
    fn evaluate(
        &self,
        x: &Vector4<f64>,
        u: &Vector2<f64>,
        h: &Vector2<f64>,
    ) -> Result<exo_models::Evaluation>;
    fn summary(&self) -> Result<String>;
    fn params(&self) -> TaweParams;
}

impl WristModelDyn for ForearmModel {
    fn name(&self) -> &str {
        Plant::name(self)
    }
    fn names(&self) -> &'static [&'static str] {
        self.coordinate_names()
    }
    fn evaluate(
        &self,
        x: &Vector4<f64>,
        u: &Vector2<f64>,
        h: &Vector2<f64>,
    ) -> Result<exo_models::Evaluation> {
        Ok(WristModel::evaluate(self, x, u, h)?)
    }
    fn summary(&self) -> Result<String> {
        summary(self)
    }
    fn params(&self) -> TaweParams {
        *ForearmModel::params(self)
    }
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
        ModelCommand::Info(a) => {
            let model = build(&a)?;
            print!("{}", model.summary()?);
        }
    }
    Ok(())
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
fn summary<M: WristModel + WristModelDyn>(model: &M) -> Result<String> {
    let p = WristModelDyn::params(model);
    let names = model.coordinate_names();
    let zero = Vector2::zeros();
    let mut s = String::new();
    writeln!(
        s,
        "model: {} ({} coordinates: {})",
        Plant::name(model),
        names.len(),
        names.join(", ")
    )?;
    writeln!(
        s,
        "state x = [RUD, FE, dRUD, dFE] (rad, rad/s); inputs {:?} (N m)",
        model.input_names()
    )?;
    writeln!(s, "\nparameters")?;
    writeln!(s, "  gravity g = {} m/s^2 (hand: {} m/s^2)", p.g, p.g_hand)?;
    writeln!(
        s,
        "  damping b_h = {} N m s/rad (RUD, FE, SP), b_e = {} N m s/rad (TAWE joints)",
        p.b_h, p.b_e
    )?;
    writeln!(
        s,
        "  hand mass = {} kg, COM = {:?} m",
        p.hand.mass, p.hand.com
    )?;
    let origin = WristModel::evaluate(model, &Vector4::zeros(), &zero, &zero)?;
    writeln!(s, "\nat the origin (RUD, FE) = (0, 0), at rest")?;
    writeln!(s, "  q: {}", fmt_q(names, &origin.q))?;
    writeln!(s, "  M_red = {} kg m^2", fmt_m(&origin.mass))?;
    writeln!(
        s,
        "  gravity bias = [{:.5}, {:.5}] N m",
        origin.bias[0], origin.bias[1]
    )?;
    writeln!(s, "  B = {}", fmt_m(&origin.b))?;
    writeln!(
        s,
        "  qdd (no input) = [{:.3}, {:.3}] rad/s^2",
        origin.qdd[0], origin.qdd[1]
    )?;
    let lin0 = model.linearize(&Vector4::zeros(), &zero, &zero)?;
    writeln!(
        s,
        "  linearised eigenvalues: {}",
        fmt_eig(&exo_models::info_eigenvalues(&lin0))
    )?;
    let eq =
        equilibrium(model, Vector2::zeros(), &zero, &zero).context("searching the equilibrium")?;
    let at = WristModel::evaluate(
        model,
        &Vector4::new(eq.q[0], eq.q[1], 0.0, 0.0),
        &zero,
        &zero,
    )?;
    writeln!(s, "\nstatic equilibrium with zero input")?;
    writeln!(s, "  q: {}", fmt_q(names, &at.q))?;
    writeln!(s, "  M_red = {} kg m^2", fmt_m(&at.mass))?;
    writeln!(s, "  linearised eigenvalues: {}", fmt_eig(&eq.eigenvalues))?;
    Ok(s)
}

fn fmt_eig(ev: &[nalgebra::Complex<f64>]) -> String {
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
