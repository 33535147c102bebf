//! Arbitrary bytes into the scenario reader (TOML, then the checks of every key and across
//! keys), also with an override: an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sim::scenario::Override;
use sim::Scenario;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(s) = Scenario::from_toml(&text, "fuzz") {
        // A valid scenario writes itself back as TOML that reads the same.
        let resolved = s.to_toml().expect("a valid scenario serialises");
        assert_eq!(Scenario::from_toml(&resolved, "resolved").as_ref(), Ok(&s));
    }
    // The first line as an override of a built-in.
    if let Some(line) = text.lines().next() {
        if let Ok(o) = Override::parse(line) {
            let _ = Scenario::from_toml_with(sim::scenario::BUILTINS[0].1, "fuzz", &[o]);
        }
    }
});
