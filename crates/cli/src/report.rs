//! The results section of `tremor-mpc paper` (`report.md`): the settings, a verdict on each of
//! the paper's claims, this project's targets, and where we differ from the paper. Every number
//! comes from the runs passed in.

use sim::sweep::{best_within, SweepPoint};
use sim::{MetricSettings, Scenario, ScenarioResult};
use std::fmt::Write as _;

/// One simulated scenario of the paper run: what was run, its result, and where its figures are.
pub(crate) struct Outcome {
    /// The scenario as run.
    pub scenario: Scenario,
    /// Its runs.
    pub result: ScenarioResult,
    /// The figure names written (`errors`, `error_psd`, ...).
    pub figures: Vec<String>,
    /// The folder of its files, relative to `report.md`.
    pub dir: String,
}

/// Everything the results section is made from.
pub(crate) struct PaperRuns {
    /// The built-in scenarios.
    pub builtins: Vec<Outcome>,
    /// `tawe-tremor-active` with the plant's hand mass scaled (`plant.mass_scale`).
    pub mass: Vec<Outcome>,
    /// The sweep on `tawe-tremor`.
    pub sweep: Vec<SweepPoint>,
}

impl PaperRuns {
    fn get(&self, name: &str) -> Option<&Outcome> {
        self.builtins.iter().find(|o| o.scenario.name == name)
    }
}

/// `v` with `prec` decimals, or `n/a` when it is not finite (no NaN reaches the report).
pub(crate) fn num(v: f64, prec: usize) -> String {
    if v.is_finite() {
        format!("{v:.prec$}")
    } else {
        "n/a".to_string()
    }
}

/// A removed fraction as a percentage (two decimals from 99 % up, so 99.96 is not "100.0").
pub(crate) fn pct(f: f64) -> String {
    format!("{} %", num(100.0 * f, if f >= 0.99 { 2 } else { 1 }))
}

/// A removed fraction of power in dB (negative: less power).
fn db(f: f64) -> f64 {
    10.0 * (1.0 - f).log10()
}

/// `RUD x (dB), FE y (dB)` of a per-axis removed fraction.
fn cut(r: [f64; 2]) -> String {
    let (a, b) = (num(db(r[0]), 1), num(db(r[1]), 1));
    format!("RUD {} ({a} dB), FE {} ({b} dB)", pct(r[0]), pct(r[1]))
}

/// A link to figure `name` of `o`, if it was written.
fn fig(o: &Outcome, name: &str) -> String {
    match o.figures.iter().any(|f| f == name) {
        true => format!("[{}/{name}]({}/{name}.png)", o.dir, o.dir),
        false => format!("(no `{name}` figure)"),
    }
}

fn verdict(ok: bool) -> &'static str {
    ["not reproduced", "reproduced"][usize::from(ok)]
}

fn band_power(o: &Outcome, key: &str) -> Option<[f64; 2]> {
    o.result
        .runs
        .iter()
        .find(|r| r.key == key)?
        .metrics
        .band_power
}

/// A claim's section: `title`, then `body`, or a "not reproduced" line when its data is missing.
fn section(title: &str, body: Option<String>) -> String {
    let body = body.unwrap_or_else(|| {
        "The scenario or its band powers are missing. **Verdict: not reproduced.**\n\n".into()
    });
    format!("### {title}\n\n{body}")
}

/// The results section: settings, claims and targets.
pub(crate) fn results(runs: &PaperRuns) -> String {
    let mut s = settings(runs).unwrap_or_default();
    s.push_str("## The paper's claims\n\n");
    s.push_str(&section(
        "(a) MPC tracking error within 0.07 rad",
        claim_tracking(runs),
    ));
    let title = "(b) MPC suppresses tremor better than PD (tawe-tremor)";
    s.push_str(&section(title, claim_pd(runs)));
    let title = "(c) The paper's BMFLC variant: \"only slight improvement in FE, none in RUD\"";
    s.push_str(&section(title, claim_bmflc(runs)));
    let title = "(d) The paper's future work, active suppression from past data: `mpc_active`";
    s.push_str(&section(title, claim_active(runs)));
    s.push_str(&targets(runs));
    s
}

/// A readable name of `mpc_active`'s estimator (its `Debug` name otherwise).
fn estimator_name(debug: &str) -> &str {
    match debug {
        "Kalman" => "Kalman-filter BMFLC",
        "Bmflc" => "BMFLC (LMS)",
        "Wflc" => "WFLC",
        other => other,
    }
}

fn settings(runs: &PaperRuns) -> Option<String> {
    let sc = &runs.get("tawe-tremor")?.scenario;
    let (m, settle, band) = (
        sim::mpc_settings(sc),
        MetricSettings::default().settle,
        sc.tremor_band(),
    );
    let w = &m.weights;
    let mut seeds: Vec<u64> = runs.builtins.iter().map(|o| o.scenario.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let seeds: Vec<String> = seeds.iter().map(u64::to_string).collect();
    let seeds = seeds.join(", ");
    let rec = runs
        .get("tawe-tremor-recorded")
        .map(|o| o.scenario.tremor_band());
    let rec = rec.map_or(String::new(), |b| {
        format!(" ({}-{} Hz for the recorded tremor)", b.0, b.1)
    });
    let mut s = format!(
        "## Settings\n\nMPC (the paper's, eq. 7-10): horizon N = {}, dt = {} s, re-linearised \
         every {} steps; Q = diag({:?}), P = diag({:?}), R = diag({:?}) (the paper's \
         convention). PD + gravity feed-forward: kp = {:?} N m/rad, kd = {:?} N m s/rad. Seed of \
         the tremor and reference generators: {seeds}. The metrics skip the first {settle} s \
         (settling window); reductions are of the angle error's power in the tremor band, \
         {}-{} Hz{rec}, relative to `passive`.\n\n",
        m.horizon, m.dt, m.linearize_every, w.q, w.p, w.r, sc.pd.kp, sc.pd.kd, band.0, band.1,
    );
    let a = sc.active_settings();
    let kind = format!("{:?}", a.estimator);
    let lms = match kind.as_str() {
        "Kalman" => String::new(),
        _ => format!(", LMS gain {}", a.mu),
    };
    let _ = write!(
        s,
        "`mpc_active`: a torque-balance observer of the wearer's torque; per axis a {} over \
         {}-{} Hz at {} Hz spacing{lms} forecasting its tremor over the horizon (bounded to {} N \
         m); voluntary low-pass {} Hz; hold = {} (1: track the reference; a `free` reference \
         sets 0: follow the wearer). The MPC's weights are the paper's; its input reference is \
         the passive gravity hold plus the torque cancelling the forecast tremor.\n\n",
        estimator_name(&kind),
        a.band_hz[0],
        a.band_hz[1],
        a.spacing_hz,
        a.max_torque,
        a.voluntary_hz,
        a.hold,
    );
    s.push_str(
        "**What `passive` is.** Our `passive` is the exoskeleton holding the pose against \
         gravity with no feedback; the paper's \"passive suppression\" is our `mpc` (the MPC \
         without a tremor model).\n\n",
    );
    Some(s)
}

fn claim_tracking(runs: &PaperRuns) -> Option<String> {
    let mut s = String::new();
    let mut ok = true;
    for o in runs
        .builtins
        .iter()
        .filter(|o| o.scenario.name.ends_with("-tracking"))
    {
        let m = &o.result.runs.iter().find(|r| r.key == "mpc")?.metrics;
        let (e, r) = (m.max_error, m.rms_error);
        ok &= e.iter().all(|v| *v <= 0.07);
        let _ = writeln!(
            s,
            "- `{}` (`mpc`): max |error| RUD {} rad, FE {} rad (RMS {} / {} rad) after the \
             settling window, {}.",
            o.scenario.name,
            num(e[0], 4),
            num(e[1], 4),
            num(r[0], 4),
            num(r[1], 4),
            fig(o, "errors")
        );
    }
    (!s.is_empty()).then(|| {
        let v = verdict(ok);
        s + &format!(
            "\n**Verdict: {v}** (both models, one reference: [tracking](tracking.png)).\n\n"
        )
    })
}

fn claim_pd(runs: &PaperRuns) -> Option<String> {
    let o = runs.get("tawe-tremor")?;
    let (mpc, pd) = (
        o.result.band_reduction("mpc")?,
        o.result.band_reduction("pd")?,
    );
    let ok = (0..2).all(|a| mpc[a] > pd[a]);
    let mut s = format!(
        "Tremor-band error power removed vs passive: `mpc` {}; `pd` {} ({}).\n\n**Verdict: {}** \
         at our default PD gains (the paper gives none).\n\nCaveat from the sweep \
         ([sweep](sweep/sweep.png)), at equal effort: ",
        cut(mpc),
        cut(pd),
        fig(o, "error_psd"),
        verdict(ok)
    );
    let run = o.result.runs.iter().find(|r| r.key == "mpc")?;
    let effort = sim::sweep::ac_rms_torque(&run.trace, MetricSettings::default().settle);
    let lines: Vec<String> = (0..2)
        .map(|a| pd_at_effort(&runs.sweep, a, effort[a], db(mpc[a])))
        .collect();
    s.push_str(&lines.join("; "));
    Some(s + ".\n\n")
}

/// What the best PD point of the sweep spending at most `effort` on axis `a` reaches against
/// the MPC's `mpc_db`.
fn pd_at_effort(points: &[SweepPoint], a: usize, effort: f64, mpc_db: f64) -> String {
    let (axis, e) = (["RUD", "FE"][a], num(effort, 3));
    let Some(pd_db) = best_within(points, "pd", a, effort) else {
        return format!("{axis}: no PD point spends as little as the MPC's {e} N m AC-RMS");
    };
    let label = points
        .iter()
        .find(|p| p.family == "pd" && p.reduction_db[a] == pd_db)
        .map_or("?", |p| p.label.as_str());
    let d = mpc_db - pd_db;
    let how = match d {
        d if d.abs() <= 1.0 => "matches it (within 1 dB)".to_string(),
        d if d > 0.0 => format!("beats it by {} dB", num(d, 1)),
        d => format!("falls {} dB short of it", num(-d, 1)),
    };
    format!(
        "{axis}: the best PD spending no more than the MPC's {e} N m AC-RMS (`{label}`) reaches \
         {} dB against the MPC's {} dB, so it {how}",
        num(pd_db, 1),
        num(mpc_db, 1)
    )
}

/// `g` dB of improvement in words (0.3-3 dB is slight, within +-0.3 dB none).
fn change(g: f64) -> &'static str {
    match g {
        g if g > 3.0 => "a clear improvement",
        g if g > 0.3 => "a slight improvement",
        g if g >= -0.3 => "no change",
        _ => "worse",
    }
}

fn claim_bmflc(runs: &PaperRuns) -> Option<String> {
    let o = runs.get("tawe-tremor-active")?;
    let (m, b) = (band_power(o, "mpc")?, band_power(o, "mpc_bmflc_paper")?);
    let (r_m, r_b) = (
        o.result.band_reduction("mpc")?,
        o.result.band_reduction("mpc_bmflc_paper")?,
    );
    // Improvement of the variant over the plain MPC, dB (positive: less tremor-band power).
    let g = [0, 1].map(|a| 10.0 * (m[a] / b[a]).log10());
    let (rud, fe) = (change(g[0]), change(g[1]));
    let v = match (fe == "a slight improvement", rud == "no change") {
        (true, true) => "reproduced",
        (false, true) => "partly reproduced (RUD as the paper says, not FE)",
        (true, false) => "partly reproduced (FE as the paper says, not RUD)",
        (false, false) => "not reproduced",
    };
    Some(format!(
        "`mpc_bmflc_paper` (eq. 13-18) removes {} of passive's tremor-band power, the plain \
         `mpc` {}: against `mpc` the variant shows in RUD {rud} ({} dB), in FE {fe} ({} dB), \
         {}.\n\n**Verdict: {v}.** (Slight: 0.3-3 dB better; none: within 0.3 dB.)\n\n",
        cut(r_b),
        cut(r_m),
        num(g[0], 1),
        num(g[1], 1),
        fig(o, "errors")
    ))
}

fn claim_active(runs: &PaperRuns) -> Option<String> {
    let o = runs.get("tawe-tremor-active")?;
    let (act, mpc) = (band_power(o, "mpc_active")?, band_power(o, "mpc")?);
    let vs_mpc = [0, 1].map(|a| 1.0 - act[a] / mpc[a]);
    let ok = vs_mpc.iter().all(|v| *v > 0.0);
    Some(format!(
        "On `tawe-tremor-active`, `mpc_active` removes {} of passive's tremor-band error power, \
         and {} of what `mpc` leaves ({}, {}).\n\n**Verdict: {}** in simulation: forecasting \
         the tremor from its past {} the plain MPC on both axes.\n\n",
        cut(o.result.band_reduction("mpc_active")?),
        cut(vs_mpc),
        fig(o, "errors"),
        fig(o, "error_psd"),
        ["not achieved", "achieved"][usize::from(ok)],
        ["does not improve on", "improves on"][usize::from(ok)],
    ))
}

/// One target of this project: what, and the measured value with met or not (`None`: not run).
type Target = (String, Option<(String, bool)>);

/// `mpc_active`'s removed fraction on `o`, and whether it is at least `min` on both axes.
fn cut_at_least(o: Option<&Outcome>, min: f64) -> Option<(String, bool)> {
    let r = o?.result.band_reduction("mpc_active")?;
    Some((
        format!("{} / {}", pct(r[0]), pct(r[1])),
        r.iter().all(|v| *v >= min),
    ))
}

fn more_than_mpc(o: Option<&Outcome>) -> Option<(String, bool)> {
    let (a, m) = (
        o?.result.band_reduction("mpc_active")?,
        o?.result.band_reduction("mpc")?,
    );
    let text = format!(
        "{} vs {} / {} vs {}",
        pct(a[0]),
        pct(m[0]),
        pct(a[1]),
        pct(m[1])
    );
    Some((text, a[0] > m[0] && a[1] > m[1]))
}

fn no_violations(o: Option<&Outcome>) -> Option<(String, bool)> {
    let m = &o?
        .result
        .runs
        .iter()
        .find(|r| r.key == "mpc_active")?
        .metrics;
    let (t, x) = (m.torque_limit_violations, m.state_limit_violations);
    Some((
        format!("{t} torque, {x} state violations"),
        t == 0 && x == 0,
    ))
}

fn voluntary(o: Option<&Outcome>) -> Option<(String, bool)> {
    let v = o?.result.voluntary_ratio("mpc_active")?;
    let ok = v.iter().all(|x| (0.9..=1.1).contains(x));
    Some((format!("{} / {}", num(v[0], 3), num(v[1], 3)), ok))
}

fn targets(runs: &PaperRuns) -> String {
    let (act, vol) = (
        runs.get("tawe-tremor-active"),
        runs.get("tawe-voluntary-tremor"),
    );
    let ta = "tawe-tremor-active: `mpc_active`";
    let mut t: Vec<Target> = vec![
        (
            format!("{ta} cuts >= 99 % (RUD / FE)"),
            cut_at_least(act, 0.99),
        ),
        (
            format!("{ta} cuts more than `mpc` (RUD / FE)"),
            more_than_mpc(act),
        ),
        (
            format!("{ta} without torque- or state-limit violations"),
            no_violations(act),
        ),
    ];
    t.extend((0..2).map(|a| front_target(&runs.sweep, a)));
    t.push((
        "tawe-voluntary-tremor: `mpc_active` cuts >= 95 %".into(),
        cut_at_least(vol, 0.95),
    ));
    let what = "tawe-voluntary-tremor: `mpc_active`'s voluntary-band amplitude ratio in [0.9, 1.1]";
    t.push((what.into(), voluntary(vol)));
    let rec = runs.get("tawe-tremor-recorded");
    t.push((
        "tawe-tremor-recorded: `mpc_active` cuts >= 90 %".into(),
        cut_at_least(rec, 0.90),
    ));
    let nominal = act.and_then(|o| band_power(o, "passive"));
    t.extend(runs.mass.iter().map(|o| mass_target(o, nominal)));
    let mut s = String::from(
        "## Targets of this project\n\n| id | target | measured | verdict |\n|---|---|---|---|\n",
    );
    for (i, (what, m)) in t.iter().enumerate() {
        let (measured, met) = m.clone().unwrap_or(("not run".into(), false));
        let v = if met { "met" } else { "not met" };
        let _ = writeln!(s, "| T{} | {what} | {measured} | {v} |", i + 1);
    }
    let met = t
        .iter()
        .filter(|x| x.1.as_ref().is_some_and(|m| m.1))
        .count();
    let _ = writeln!(s, "\n{met} of {} targets met.\n", t.len());
    s + &mass_notes(runs, t.len())
}

/// The front target on axis `a`: the best `mpc_active` point at least 10 dB below the best PD
/// point spending no more AC-RMS torque.
fn front_target(points: &[SweepPoint], a: usize) -> Target {
    let what = format!(
        "sweep ({}): the best `mpc_active` point >= 10 dB below the best PD point spending no \
         more AC-RMS torque",
        ["RUD", "FE"][a]
    );
    let p = points
        .iter()
        .filter(|p| p.family == "mpc_active" && p.reduction_db[a].is_finite())
        .min_by(|x, y| x.reduction_db[a].total_cmp(&y.reduction_db[a]));
    let m = p.map(|p| {
        let (d, e) = (p.reduction_db[a], p.ac_rms_torque[a]);
        let head = format!("`{}`: {} dB at {} N m", p.label, num(d, 1), num(e, 3));
        match best_within(points, "pd", a, e) {
            Some(pd) => (
                format!(
                    "{head}; best PD there {} dB (margin {} dB)",
                    num(pd, 1),
                    num(pd - d, 1)
                ),
                d <= pd - 10.0,
            ),
            None => (format!("{head}; no PD point spends that little"), true),
        }
    });
    (what, m)
}

/// The mass-scale target of `o`: `mpc_active` >= 95 % relative to the nominal-mass passive run.
fn mass_target(o: &Outcome, nominal: Option<[f64; 2]>) -> Target {
    let what = format!(
        "tawe-tremor-active, hand mass x{}: `mpc_active` cuts >= 95 % (vs nominal-mass passive)",
        o.scenario.plant.mass_scale
    );
    let m = o
        .result
        .runs
        .iter()
        .find(|r| r.key == "mpc_active")
        .and_then(|r| {
            if let Some((t, _)) = &r.trace.ended_early {
                return Some((format!("ended early at t = {} s", num(*t, 2)), false));
            }
            let (b, p) = (r.metrics.band_power?, nominal?);
            let red = [0, 1].map(|a| 1.0 - b[a] / p[a]);
            Some((
                format!("{} / {}", pct(red[0]), pct(red[1])),
                red.iter().all(|v| *v >= 0.95),
            ))
        });
    (what, m)
}

/// What the passive hold did on the scaled plants (the last of `n` targets are theirs), and the
/// reference the targets use.
fn mass_notes(runs: &PaperRuns, n: usize) -> String {
    if runs.mass.is_empty() {
        return String::new();
    }
    let notes: Vec<String> = runs
        .mass
        .iter()
        .map(|o| {
            let scale = o.scenario.plant.mass_scale;
            let passive = o.result.runs.iter().find(|r| r.key == "passive");
            let note = match passive.map(|r| &r.trace.ended_early) {
                Some(Some((t, why))) => format!(
                    "the passive hold cannot hold the {} hand and leaves the model's range at \
                     t = {} s ({why})",
                    ["heavier", "lighter"][usize::from(scale < 1.0)],
                    num(*t, 2)
                ),
                Some(None) => "the passive hold runs to the end".to_string(),
                None => "no passive run".to_string(),
            };
            format!(" at x{scale}, {note}, {}", fig(o, "angles"))
        })
        .collect();
    format!(
        "Mass-scale runs (T{}-T{n}): the plant's hand mass (and inertia) scaled, the controllers \
         keeping the nominal model. Their reductions are taken relative to the **nominal-mass** \
         `passive` run of `tawe-tremor-active`, not to the passive hold on the scaled \
         plant:{}.\n\n",
        n + 1 - runs.mass.len(),
        notes.join(";")
    )
}

/// The paper's BMFLC variant's defaults `(f_min, f_max, n, s)` (what `mpc_bmflc_paper` runs).
fn bmflc_paper_defaults() -> Option<(f64, f64, usize, f64)> {
    match sim::ControllerConfig::MpcBmflcPaper(Box::default()) {
        sim::ControllerConfig::MpcBmflcPaper(p) => Some((p.f_min, p.f_max, p.n_freq, p.s)),
        _ => None,
    }
}

/// "Where we differ from the paper" and "For scale".
pub(crate) fn differences(runs: &PaperRuns) -> String {
    let seed = runs
        .get("tawe-tremor")
        .map_or("n/a".into(), |o| o.scenario.seed.to_string());
    let bmflc = bmflc_paper_defaults().map_or("unknown settings".into(), |(lo, hi, n, s)| {
        format!("{lo}-{hi} Hz, n = {n} frequencies per axis, S = {s} I")
    });
    let rec = runs
        .get("tawe-tremor-recorded")
        .and_then(|o| o.result.band_reduction("mpc_active"));
    let ours = rec.map_or(String::new(), |r| {
        format!(
            " (`mpc_active` on the recorded tremor: {} / {})",
            pct(r[0]),
            pct(r[1])
        )
    });
    format!(
        "## Where we differ from the paper\n\n\
         - Dynamics: the plant is the exact constrained forearm + TAWE model (coordinate \
         partitioning of its 7 loop-closure constraints), not the authors' simulator with its \
         soft constraint; the MPC's linearisation is exact (dual numbers).\n\
         - Tremor: the authors' harmonic-sum generator with our seed ({seed}); theirs is not \
         published, so the curves differ sample by sample and only the statistics compare.\n\
         - The BMFLC variant (eq. 13-18): the paper gives no band, n or S; ours uses {bmflc}.\n\
         - Baseline: our `passive` is the gravity hold with no feedback; the paper's \"passive \
         suppression\" is our `mpc`. The paper reads oscillation amplitudes off figures; we \
         measure tremor-band power after a settling window.\n\n\
         ## For scale\n\nReal devices reach 80-94 % tremor-power reduction in patients (WOTAS, \
         Rocon et al. 2007; Herrnstadt et al. 2019) and 89 % on a bench-top wrist suppressor \
         replaying 18 recorded tremors (Zhou et al. 2022). Ours are simulation figures{ours}: a \
         known model, ideal actuators and sensors, no compliance between cuff and skin; they \
         bound what the control scheme can do, not what a device will.\n\n"
    )
}
