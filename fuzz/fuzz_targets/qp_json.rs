//! Arbitrary bytes into the `ocp-qp-json/1` reader: an error naming the problem, never a panic
//! or an allocation beyond the reader's caps.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Err(e) = ocp_qp::json::from_str(&text) {
        assert!(!e.to_string().is_empty());
    }
});
