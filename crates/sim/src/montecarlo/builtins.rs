//! The built-in studies (also examples of the study format).

/// The built-in studies as TOML, by name.
pub const BUILTIN_STUDIES: [(&str, &str); 1] = [(
    "tawe-tremor-mismatch",
    r#"# The paper's tremor-suppression setting (`tawe-tremor`, 20 s) on wrists that differ from
# the controllers' model: the hand's mass, inertia and centre of mass +-30 %, the wrist's
# damping halved to doubled, its SP coupling +-30 %; Parkinsonian or essential tremor of
# 0.05-0.15 N m with its band shifted by +-20 %; angle noise up to 2 mrad (rates 10 times
# that) and a measurement delay of 0-2 control steps.
name = "tawe-tremor-mismatch"
scenario = "tawe-tremor"
samples = 1000
seed = 2026

[set]
duration = 20.0
controllers = ["passive", "pd", "mpc", "mpc_active"]

[[draw]]
key = "plant.mass_scale"
uniform = [0.7, 1.3]

[[draw]]
key = "plant.inertia_scale"
uniform = [0.7, 1.3]

[[draw]]
key = "plant.com_scale"
uniform = [0.7, 1.3]

[[draw]]
key = "plant.damping_scale"
uniform = [0.5, 2.0]

[[draw]]
key = "plant.sp_coupling"
uniform = [0.7, 1.3]

[[draw]]
key = "tremor.kind"
choice = ["parkinsonian", "essential"]

[[draw]]
key = "tremor.amplitude"
uniform = [0.05, 0.15]

[[draw]]
key = "tremor.band"
scale = [0.8, 1.2]

[[draw]]
key = "measurement.noise_std"
uniform = [0.0, 0.002]
times = [1.0, 1.0, 10.0, 10.0]

[[draw]]
key = "measurement.delay_steps"
integers = [0, 2]
"#,
)];
