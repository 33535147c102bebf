//! Parsing of comma-separated numeric arguments such as `--state -0.1,0.2,0,0`.

use anyhow::{bail, Context, Result};

/// Parses exactly `N` comma-separated finite numbers for option `name`.
pub fn parse_vector<const N: usize>(name: &str, text: &str) -> Result<[f64; N]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != N {
        bail!(
            "--{name} expects {N} comma-separated numbers, got {} in `{text}`",
            parts.len()
        );
    }
    let mut out = [0.0; N];
    for (k, (slot, part)) in out.iter_mut().zip(&parts).enumerate() {
        let v: f64 = part
            .parse()
            .with_context(|| format!("--{name}: entry {} `{part}` is not a number", k + 1))?;
        if !v.is_finite() {
            bail!("--{name}: entry {} is {v}; values must be finite", k + 1);
        }
        *slot = v;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_negative_values_and_rejects_bad_ones() {
        assert_eq!(
            parse_vector::<4>("state", "-0.1,0.2,0,0").unwrap(),
            [-0.1, 0.2, 0.0, 0.0]
        );
        assert!(parse_vector::<4>("state", "0,0,0")
            .unwrap_err()
            .to_string()
            .contains("expects 4"));
        assert!(parse_vector::<2>("input", "1,x")
            .unwrap_err()
            .to_string()
            .contains("`x`"));
        assert!(parse_vector::<2>("input", "1,NaN")
            .unwrap_err()
            .to_string()
            .contains("finite"));
        assert!(parse_vector::<2>("input", "inf,1").is_err());
    }
}
