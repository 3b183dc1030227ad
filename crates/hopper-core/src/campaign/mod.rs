//! Optimisation campaigns: many independent learning runs of the §IV.A learner over one robot
//! and terrain (or several), each from its own random stream, and the summaries Figs. 5 and 8
//! plot. A run learns either the paper's open-loop sequence or a feedback policy
//! ([`crate::learn::feedback`]).
//!
//! Run `i` of a campaign with seed `s` draws from `ChaCha8Rng::seed_from_u64(s)` on stream `i`,
//! so a run's result depends only on (configuration, `s`, `i`): never on which thread ran it or
//! in what order. The caller decides how to schedule runs (the CLI uses rayon). With several
//! training terrains, episode `e` of run `i` runs on terrain `next_u64() % n` of a second
//! stream, `TERRAIN_STREAM + i` of the same seed, so the learner's own draws are unchanged.
//!
//! One file per job: the configuration and its checks (`config.rs`), the document with its
//! runs, summary and digests (`document.rs`), which run a reader takes (`select.rs`), the
//! runners (`run.rs`) and the cache of cycle-boundary states they share (`prefix.rs`).

use serde::Serialize;

mod config;
mod document;
mod prefix;
mod run;
mod select;

pub use config::{CampaignConfig, PolicyKind, ROBOT_STREAM};
pub use document::{
    summarize, BestEpisode, CampaignDoc, CampaignUse, RunResult, Summary, CAMPAIGN_SCHEMA, CAMPAIGN_SCHEMAS,
    CAMPAIGN_SCHEMA_V1, CAMPAIGN_SCHEMA_V2, CAMPAIGN_SCHEMA_V3, CAMPAIGN_SCHEMA_V4, RENAMED_KEYS,
};
pub use prefix::{PrefixCache, SharedPrefixes};
pub use run::{run_episode, run_one, run_rng, terrain_rng, TERRAIN_STREAM};
pub use select::{select_run, PolicySpec};

/// SHA-256 of `doc`'s compact JSON ([`crate::report::to_json`]), in lowercase hex: the digest
/// every digest of a campaign file is.
fn digest_of<T: Serialize>(doc: &T) -> String {
    digest_in(doc, CAMPAIGN_SCHEMA)
}

/// [`digest_of`] as a file of revision `schema` has it: over the keys as that revision names
/// them ([`in_revision`]).
fn digest_in<T: Serialize>(doc: &T, schema: &str) -> String {
    crate::report::sha256_hex(in_revision(crate::report::to_json(doc), schema).as_bytes())
}

/// The compact JSON `text` of a campaign document (or a part of one) with its keys as revision
/// `schema` names them: the current revision's as they are, an older one's renamed back
/// ([`RENAMED_KEYS`]), so an older file is read, checked and written back in its own bytes.
fn in_revision(text: String, schema: &str) -> String {
    let revision: u32 = schema.rsplit('/').next().and_then(|n| n.parse().ok()).unwrap_or(u32::MAX);
    RENAMED_KEYS
        .iter()
        .filter(|(_, _, renamed_in, _)| revision < *renamed_in)
        .fold(text, |t, (new, old, _, within)| rename_key(&t, new, old, within))
}

/// `text` with the key `new` renamed `old`: everywhere for an empty `within`, else only inside
/// the (flat) objects under the key `within`.
fn rename_key(text: &str, new: &str, old: &str, within: &str) -> String {
    let (new, old) = (format!("\"{new}\":"), format!("\"{old}\":"));
    if within.is_empty() {
        return text.replace(&new, &old);
    }
    let open = format!("\"{within}\":{{");
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find(&open) {
        let body = i + open.len();
        let end = rest[body..].find('}').map_or(rest.len(), |j| body + j);
        out.push_str(&rest[..body]);
        out.push_str(&rest[body..end].replace(&new, &old));
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests;
