//! `bench --trace FILE`: the run as Chrome trace / Perfetto JSON. One complete event per pass
//! per frame on the GPU track, from the pass's timestamps (ticks times `timestampPeriod`),
//! carrying its kind and the images it reads and writes in the compiled plan; the CPU's
//! recording and submit-to-fence wait on tracks of their own, so the gaps show.

use crate::graph::execute::FrameStats;
use crate::graph::FrameDesc;
use serde_json::{json, Value};

/// One measured frame: when its recording began (µs since the run's start) and what it cost.
pub struct TracedFrame {
    pub start_us: f64,
    pub stats: FrameStats,
}

const GPU: u32 = 1;
const CPU: u32 = 2;

/// The trace of `frames` of the plan of `desc`.
pub fn trace(desc: &FrameDesc, frames: &[TracedFrame]) -> Value {
    let mut events = vec![
        json!({"ph": "M", "name": "process_name", "pid": GPU, "args": {"name": "GPU (timestamps)"}}),
        json!({"ph": "M", "name": "process_name", "pid": CPU, "args": {"name": "CPU"}}),
        json!({"ph": "M", "name": "thread_name", "pid": CPU, "tid": 1, "args": {"name": "record"}}),
        json!({"ph": "M", "name": "thread_name", "pid": CPU, "tid": 2, "args": {"name": "submit to fence"}}),
    ];
    for (k, f) in frames.iter().enumerate() {
        let record_us = f.stats.record_ms * 1e3;
        events.push(json!({
            "ph": "X", "name": format!("record frame {k}"), "cat": "cpu", "pid": CPU, "tid": 1,
            "ts": f.start_us, "dur": record_us,
        }));
        let submit = f.start_us + record_us;
        events.push(json!({
            "ph": "X", "name": format!("frame {k}"), "cat": "cpu", "pid": CPU, "tid": 2,
            "ts": submit, "dur": f.stats.submit_wait_ms * 1e3,
        }));
        // The GPU starts about when the command buffer is submitted.
        for p in &f.stats.passes {
            let pass = desc.pass(p.pass);
            let names = |write: bool| -> Vec<String> {
                pass.uses
                    .iter()
                    .filter(|u| u.access.info().write == write)
                    .map(|u| desc.image(u.image).name.clone())
                    .collect()
            };
            events.push(json!({
                "ph": "X", "name": p.name, "cat": p.kind, "pid": GPU, "tid": 1,
                "ts": submit + p.start_ms * 1e3, "dur": p.gpu_ms * 1e3,
                "args": {"frame": k, "kind": p.kind, "reads": names(false), "writes": names(true)},
            }));
        }
    }
    json!({"traceEvents": events, "displayTimeUnit": "ms"})
}
