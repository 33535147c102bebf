//! The built-in scenarios (the paper's settings and the active-suppression studies).

/// The built-in scenarios as TOML (also the examples of the format).
pub const BUILTINS: [(&str, &str); 7] = [
    (
        "tawe-tremor",
        r#"name = "tawe-tremor"
model = "tawe"
duration = 5.0
seed = 2026
controllers = ["passive", "pd", "mpc"]
[reference]
kind = "hold"
pose = [-0.1, 0.3]
[tremor]
kind = "parkinsonian"
amplitude = 0.1
"#,
    ),
    (
        "tawe-tracking",
        r#"name = "tawe-tracking"
model = "tawe"
duration = 10.0
seed = 2026
controllers = ["pd", "mpc"]
[reference]
kind = "quasiperiodic"
offset = [-0.1, 0.2]
[tremor]
kind = "none"
"#,
    ),
    (
        "forearm-tracking",
        r#"name = "forearm-tracking"
model = "forearm"
duration = 10.0
seed = 2026
controllers = ["pd", "mpc"]
[reference]
kind = "quasiperiodic"
offset = [-0.1, 0.2]
[tremor]
kind = "none"
"#,
    ),
    (
        "tawe-tremor-active",
        r#"name = "tawe-tremor-active"
model = "tawe"
duration = 5.0
seed = 2026
controllers = ["passive", "pd", "mpc", "mpc_active", "mpc_bmflc_paper"]
[reference]
kind = "hold"
pose = [-0.1, 0.3]
[tremor]
kind = "parkinsonian"
amplitude = 0.1
"#,
    ),
    (
        "tawe-voluntary-tremor",
        r#"name = "tawe-voluntary-tremor"
model = "tawe"
duration = 10.0
seed = 2026
controllers = ["passive", "pd", "mpc", "mpc_active"]
# No known reference: the wearer moves slowly (0.2-0.5 Hz) from a pose the passive hold keeps
# (at extended FE poses the passive hold is unstable and the motion would be its drift).
[reference]
kind = "free"
pose = [-0.1, -0.3]
[tremor]
kind = "parkinsonian"
amplitude = 0.1
[voluntary]
amplitude = [0.02, 0.02]
band = [0.2, 0.5]
harmonics = 4
"#,
    ),
    (
        "tawe-tremor-recorded",
        r#"name = "tawe-tremor-recorded"
model = "tawe"
duration = 10.0
seed = 2026
controllers = ["passive", "pd", "mpc", "mpc_active"]
[reference]
kind = "hold"
pose = [-0.1, 0.3]
# The torque that reproduces recorded Parkinsonian tremor (chfig7, bilateral postural tremor,
# 100 Hz gyroscope) on the model under the passive hold, band-passed to 3-7 Hz: FE from the
# left hand's F/E+ channel as recorded; RUD (the recordings have none) from the right hand's
# F+/E channel, ten times enlarged (its tremor is 20 times weaker than the left's).
[tremor]
kind = "recorded-motion"
file = "builtin:chfig7"
has_time = true
rate_hz = 100.0
rud_channel = 0
fe_channel = 1
gain = [-0.17453292519943295, 0.017453292519943295]
band = [3.0, 7.0]
"#,
    ),
    (
        "faults",
        r#"name = "faults"
model = "tawe"
duration = 5.0
seed = 2026
controllers = ["passive", "pd", "mpc", "mpc_active"]
[reference]
kind = "hold"
pose = [-0.1, 0.3]
[tremor]
kind = "parkinsonian"
amplitude = 0.1
# The interior point: capped at one iteration it fails where the start's transient needs more
# (the warm-started active set often needs none at all, so its cap would not bite).
[mpc]
solver = "riccati"
# Every fault in one run (see sim::faults), each recovered from before the next.
[faults]
start = [-0.1, 0.3, -5.0, 0.0]   # dRUD beyond its -4.71 rad/s limit
[[faults.events]]
kind = "qp-iteration-cap"       # over the start's transient
t = 0.0
steps = 50
cap = 1
[[faults.events]]
kind = "nan"
t = 1.5
steps = 5
state = 1
[[faults.events]]
kind = "infinite"
t = 2.0
steps = 3
state = 3
[[faults.events]]
kind = "dropout"                # 50 ms: past the 20 ms on the prediction, then the hold
t = 2.5
steps = 25
[[faults.events]]
kind = "spike"
t = 3.0
steps = 2
size = [0.0, 0.5, 0.0, 0.0]
[[faults.events]]
kind = "linearization-failure"
t = 4.0
steps = 50
"#,
    ),
];
