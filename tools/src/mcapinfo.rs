//! `rpl-tools mcap info|dump`: what a recording holds, and one topic as JSON lines. A file whose writer was
//! killed (no summary at the end) is read message by message up to its last complete chunk, and the report
//! says so.

use serde_json::{json, Value};
use std::collections::BTreeMap;

/// A description of the recording.
pub fn info(bytes: &[u8]) -> Value {
    let mut channels: BTreeMap<String, (String, String, u64)> = BTreeMap::new();
    let (mut first, mut last, mut count) = (u64::MAX, 0u64, 0u64);
    let mut error = None;
    // rpl_record::messages, not mcap's MessageStream: a damaged file must not abort the process.
    for m in rpl_record::messages(bytes) {
        match m {
            Ok(m) => {
                let e = channels.entry(m.channel.topic.clone()).or_insert((
                    m.channel.schema.clone(),
                    m.channel.encoding.clone(),
                    0,
                ));
                e.2 += 1;
                first = first.min(m.log_time);
                last = last.max(m.log_time);
                count += 1;
            }
            Err(e) => {
                error = Some(e.to_string());
                break;
            }
        }
    }
    if count == 0 && error.is_some() {
        return json!({ "status": "invalid", "error": error });
    }
    let summary = mcap::Summary::read(bytes).ok().flatten();
    let metadata: Vec<String> = summary
        .as_ref()
        .map(|s| s.metadata_indexes.iter().map(|m| m.name.clone()).collect())
        .unwrap_or_default();
    let attachments: Vec<String> = summary
        .as_ref()
        .map(|s| s.attachment_indexes.iter().map(|a| a.name.clone()).collect())
        .unwrap_or_default();
    json!({
        "status": match (&error, &summary) { (None, Some(_)) => "complete", (None, None) => "no summary", _ => "truncated: recovered up to the last complete chunk" },
        "error": error,
        "messages": count,
        "start_ns": (count > 0).then_some(first),
        "end_ns": (count > 0).then_some(last),
        "duration_s": if count > 0 { (last - first) as f64 / 1e9 } else { 0.0 },
        "channels": channels.iter().map(|(t, (s, e, n))| json!({ "topic": t, "schema": s, "encoding": e, "messages": n })).collect::<Vec<_>>(),
        "metadata": metadata,
        "attachments": attachments,
    })
}

/// The messages of `topic` as JSON values (JSON messages with their log time; raw bytes in hex).
pub fn dump(bytes: &[u8], topic: &str) -> Result<Vec<Value>, String> {
    let mut out = Vec::new();
    for m in rpl_record::messages(bytes) {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                out.push(json!({ "error": e.to_string() }));
                break;
            }
        };
        if m.channel.topic != topic {
            continue;
        }
        let v = if m.channel.encoding == "json" {
            match serde_json::from_slice::<Value>(&m.data) {
                Ok(v) => json!({ "log_time_ns": m.log_time, "message": v }),
                Err(e) => json!({ "log_time_ns": m.log_time, "error": e.to_string() }),
            }
        } else {
            let hex: String = m.data.iter().map(|b| format!("{b:02x}")).collect();
            json!({ "log_time_ns": m.log_time, "bytes_hex": hex })
        };
        out.push(v);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const RUN: &[u8] = include_bytes!("../../tests/fixtures/pty_run.mcap");

    #[test]
    fn a_complete_and_a_killed_recording() {
        let i = info(RUN);
        assert_eq!(i["status"], "complete");
        assert!(i["channels"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c["topic"] == "/raw/laser/rx"));
        assert!(i["attachments"].as_array().unwrap().iter().any(|a| a == "policy.rplw"));
        // Cut as a killed run leaves it: the messages before the cut are recovered. (The policy attachment
        // fills the first 78% of this file, so the cut is in the data after it.)
        let cut = info(&RUN[..RUN.len() * 93 / 100]);
        assert!(cut["status"].as_str().unwrap().starts_with("truncated"), "{cut}");
        let (all, some) = (i["messages"].as_u64().unwrap(), cut["messages"].as_u64().unwrap());
        assert!(some > 0 && some < all, "{some} of {all}");
        let cmds = dump(RUN, "/command").unwrap();
        assert!(cmds.len() > 20 && cmds[0]["message"]["speed"].is_i64());
        let raw = dump(RUN, "/raw/base/tx").unwrap();
        assert!(raw[0]["bytes_hex"].as_str().unwrap().starts_with("aa55"));
        assert_eq!(info(b"junk")["status"], "invalid");
    }

    #[test]
    fn a_killed_compressed_recording_recovers_its_complete_chunks() {
        // An emulated run (rpl-tools sim): zstd-compressed chunks after the policy attachment.
        const SIM: &[u8] = include_bytes!("../../tests/fixtures/sim_corridor_scn.mcap");
        let all = info(SIM)["messages"].as_u64().unwrap();
        let mut last = 0;
        for percent in [70, 80, 90, 99] {
            let cut = info(&SIM[..SIM.len() * percent / 100]);
            assert!(
                cut["status"].as_str().unwrap().starts_with("truncated"),
                "{percent}%: {cut}"
            );
            let some = cut["messages"].as_u64().unwrap();
            // Cut in the summary at the end, every message is still there.
            assert!(some > 0 && some >= last && some <= all, "{percent}%: {some} of {all}");
            assert!(percent > 90 || some < all, "{percent}%: {some} of {all}");
            last = some;
        }
    }
}
