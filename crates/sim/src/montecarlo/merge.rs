//! Shards: `--shard I/K` computes a contiguous slice of a study's samples; its manifest
//! (`study.json`) names the study exactly (the spec, the base scenario's text, the sample
//! count) and the slice, so [`merge`] can check that shards belong together and cover the
//! study exactly once before joining their rows.

use super::{Row, Study, StudyError, StudySpec};
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// The `format` of `study.json`.
pub const MANIFEST_FORMAT: &str = "tremor-mpc-montecarlo/1";

/// Slice `index` (from 1) of `count` of a study.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which slice, 1..=count.
    pub index: usize,
    /// Number of slices.
    pub count: usize,
}

impl Shard {
    /// The whole study.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Parses `I/K` (`--shard`), 1 <= I <= K.
    pub fn parse(text: &str) -> Result<Self, StudyError> {
        let err = || {
            StudyError(format!(
                "--shard `{text}`: expected I/K with 1 <= I <= K, e.g. 2/8 (slice 2 of 8)"
            ))
        };
        let (i, k) = text.split_once('/').ok_or_else(err)?;
        let (index, count) = (
            i.trim().parse::<usize>().map_err(|_| err())?,
            k.trim().parse::<usize>().map_err(|_| err())?,
        );
        if index == 0 || index > count {
            return Err(err());
        }
        Ok(Self { index, count })
    }

    /// The samples of this slice of `samples`: contiguous, in order, sizes differing by at
    /// most one.
    pub fn range(self, samples: usize) -> Range<usize> {
        let at = |i: usize| ((i as u128 * samples as u128) / self.count as u128) as usize;
        at(self.index - 1)..at(self.index)
    }
}

/// `study.json`: which study and which slice of it a folder holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: String,
    /// The study's name.
    pub study: String,
    /// The study spec as TOML (with the sample count in effect).
    pub spec: String,
    /// Where the base scenario came from (a built-in or a file path).
    pub scenario_source: String,
    /// The base scenario's TOML text.
    pub scenario_text: String,
    /// The study's sample count.
    pub samples: usize,
    /// `[I, K]`: slice I of K.
    pub shard: [usize; 2],
    /// The slice's samples `[start, end)`.
    pub range: [usize; 2],
}

impl Manifest {
    /// The manifest of slice `shard` of `study`.
    pub fn new(study: &Study, shard: Shard) -> Result<Self, StudyError> {
        let r = shard.range(study.spec.samples);
        Ok(Self {
            format: MANIFEST_FORMAT.into(),
            study: study.spec.name.clone(),
            spec: study.spec.to_toml()?,
            scenario_source: study.base_source.clone(),
            scenario_text: study.base_text.clone(),
            samples: study.spec.samples,
            shard: [shard.index, shard.count],
            range: [r.start, r.end],
        })
    }

    /// As pretty JSON with a final newline.
    pub fn to_json(&self) -> Result<String, StudyError> {
        serde_json::to_string_pretty(self)
            .map(|s| s + "\n")
            .map_err(|e| StudyError(format!("writing study.json: {e}")))
    }

    /// Reads `study.json` text; `source` names it in errors.
    pub fn from_json(text: &str, source: &str) -> Result<Self, StudyError> {
        let m: Manifest = serde_json::from_str(text).map_err(|e| {
            StudyError(format!(
                "{source}: not a study.json of `tremor-mpc montecarlo`: {e}"
            ))
        })?;
        if m.format != MANIFEST_FORMAT {
            return Err(StudyError(format!(
                "{source}: `format` = {:?}, expected {MANIFEST_FORMAT:?}",
                m.format
            )));
        }
        Ok(m)
    }

    /// The study it names (checked again).
    pub fn study(&self) -> Result<Study, StudyError> {
        let spec = StudySpec::from_toml(&self.spec, &format!("study `{}`", self.study))?;
        Study::new(spec, &self.scenario_text, &self.scenario_source, None)
    }
}

/// One shard's folder, read.
#[derive(Debug, Clone, PartialEq)]
pub struct ShardData {
    /// Names the folder in errors.
    pub source: String,
    /// Its `study.json`.
    pub manifest: Manifest,
    /// The drawn keys of its `samples.csv`.
    pub drawn_keys: Vec<String>,
    /// Its rows.
    pub rows: Vec<Row>,
}

/// Joins shards of one study into the whole study's manifest and rows, after checking that
/// they name the same study, each holds exactly its slice, and together they cover every
/// sample exactly once.
pub fn merge(mut shards: Vec<ShardData>) -> Result<(Manifest, Vec<String>, Vec<Row>), StudyError> {
    let Some(first) = shards.first() else {
        return Err(StudyError("merge: no shard folders given".into()));
    };
    let (m0, s0) = (first.manifest.clone(), first.source.clone());
    for s in &shards {
        let m = &s.manifest;
        let differs = [
            ("study", m.study != m0.study),
            ("spec", m.spec != m0.spec),
            ("scenario_source", m.scenario_source != m0.scenario_source),
            ("scenario_text", m.scenario_text != m0.scenario_text),
            ("samples", m.samples != m0.samples),
        ];
        if let Some((field, _)) = differs.iter().find(|(_, d)| *d) {
            return Err(StudyError(format!(
                "{} is not a shard of the study in {s0}: their study.json `{field}` differ",
                s.source
            )));
        }
        if s.drawn_keys != first.drawn_keys {
            return Err(StudyError(format!(
                "{}: samples.csv draws other keys than {s0}'s",
                s.source
            )));
        }
        let mut held: Vec<usize> = s.rows.iter().map(|r| r.sample).collect();
        held.dedup();
        let declared: Vec<usize> = (m.range[0]..m.range[1]).collect();
        if held != declared {
            return Err(StudyError(format!(
                "{}: study.json declares samples {}..{} but samples.csv holds {} other samples \
                 (an unfinished or edited shard?)",
                s.source,
                m.range[0],
                m.range[1],
                held.len()
            )));
        }
    }
    let mut owner: Vec<Option<usize>> = vec![None; m0.samples];
    for (k, s) in shards.iter().enumerate() {
        for i in s.manifest.range[0]..s.manifest.range[1].min(m0.samples) {
            if let Some(j) = owner[i] {
                return Err(StudyError(format!(
                    "sample {i} is in both {} and {}: the shards overlap (give each slice \
                     --shard I/K of one K once)",
                    shards[j].source, s.source
                )));
            }
            owner[i] = Some(k);
        }
    }
    let missing: Vec<usize> = (0..m0.samples).filter(|i| owner[*i].is_none()).collect();
    if let (Some(lo), Some(hi)) = (missing.first(), missing.last()) {
        return Err(StudyError(format!(
            "{} of the study's {} samples are in no shard (samples {lo}..={hi} among them): a \
             shard is missing",
            missing.len(),
            m0.samples
        )));
    }
    let keys = first.drawn_keys.clone();
    shards.sort_by_key(|s| s.manifest.range[0]);
    let rows = shards.into_iter().flat_map(|s| s.rows).collect();
    let manifest = Manifest {
        shard: [1, 1],
        range: [0, m0.samples],
        ..m0
    };
    Ok((manifest, keys, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_slice_the_samples_exactly_once() {
        assert_eq!(Shard::parse("2/8").unwrap(), Shard { index: 2, count: 8 });
        for bad in ["0/4", "5/4", "1", "a/b", "1/0"] {
            assert!(
                Shard::parse(bad).unwrap_err().0.contains("--shard"),
                "{bad}"
            );
        }
        for (n, k) in [(10, 4), (3, 5), (1000, 7), (0, 2)] {
            let mut next = 0;
            for i in 1..=k {
                let r = Shard { index: i, count: k }.range(n);
                assert_eq!(r.start, next);
                assert!(r.len() <= n / k + 1);
                next = r.end;
            }
            assert_eq!(next, n);
        }
    }
}
