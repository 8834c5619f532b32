//! The machine a bench ran on: CPU model, cores, load average before and after the run,
//! the frequency governor where the kernel shows it, and the kernel's release. Every bench
//! JSON carries it (`machine`), beside the device and driver; comparing with a baseline from
//! another machine or driver warns in one line, or with `--strict` is refused (exit 2).
//!
//! lavapipe runs on the CPU, so on this project's machines the "GPU" times are CPU times: a
//! baseline from a machine with other cores, another governor or another load is another
//! measurement, however alike the scene.

use crate::image_io::read_input_text;
use serde_json::{json, Value};
use std::path::Path;
use std::sync::OnceLock;

/// The most bytes read of one of the kernel's files (`/proc/cpuinfo` of a large machine
/// included).
const MAX_PROC_BYTES: u64 = 4 << 20;

/// A file the kernel shows, trimmed; None where it is not there (another OS, a container).
fn proc_text(path: &str) -> Option<String> {
    read_input_text(Path::new(path), MAX_PROC_BYTES, "kernel file")
        .ok()
        .map(|s| s.trim().to_string())
}

/// The 1, 5 and 15 minute load averages (`/proc/loadavg`).
pub fn load_average() -> Option<[f64; 3]> {
    let text = proc_text("/proc/loadavg")?;
    parse_load(&text)
}

fn parse_load(text: &str) -> Option<[f64; 3]> {
    let mut f = text.split_whitespace().map(|x| x.parse::<f64>().ok());
    Some([f.next()??, f.next()??, f.next()??])
}

/// The first `model name` of `/proc/cpuinfo` (x86), else its `Hardware` / `CPU part` line.
fn cpu_model(cpuinfo: &str) -> Option<String> {
    ["model name", "Hardware", "Processor", "CPU part"]
        .iter()
        .find_map(|key| {
            cpuinfo.lines().find_map(|l| {
                let (k, v) = l.split_once(':')?;
                (k.trim() == *key && !v.trim().is_empty()).then(|| v.trim().to_string())
            })
        })
}

/// The load average when the bench started (see [`mark_start`]).
static START_LOAD: OnceLock<Option<[f64; 3]>> = OnceLock::new();

/// Note the load average now, as the "before" of this run (the first call counts).
pub fn mark_start() {
    START_LOAD.get_or_init(load_average);
}

/// What a bench JSON says of the machine, its load "before" as [`mark_start`] saw it (now,
/// without one) and "after" now.
pub fn describe() -> Value {
    mark_start();
    let cpuinfo = proc_text("/proc/cpuinfo").unwrap_or_default();
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    json!({
        "cpu": cpu_model(&cpuinfo),
        "cores": cores,
        "load_before": START_LOAD.get().copied().flatten(),
        "load_after": load_average(),
        "governor": proc_text("/sys/devices/system/cpu/cpu0/cpufreq/scaling_governor"),
        "kernel": proc_text("/proc/sys/kernel/osrelease"),
    })
}

/// What must be the same for two runs to be compared as one machine's: the device, its
/// driver, and the machine's CPU model, cores, governor and kernel (the load is not: it is
/// reported, and it is what the interval absorbs). Each field that differs, as
/// `field: baseline's -> this run's`; a baseline without a `machine` (written before it was
/// recorded) is one difference of its own.
pub fn differences(baseline: &Value, this: &Value) -> Vec<String> {
    let mut d = Vec::new();
    let show = |v: &Value| match v {
        Value::Null => "unknown".to_string(),
        Value::String(s) => format!("{s:?}"),
        v => v.to_string(),
    };
    for key in ["device", "driver"] {
        if baseline[key] != this[key] {
            d.push(format!(
                "{key}: {} -> {}",
                show(&baseline[key]),
                show(&this[key])
            ));
        }
    }
    if !baseline["machine"].is_object() {
        d.push("machine: not recorded in the baseline".into());
        return d;
    }
    for key in ["cpu", "cores", "governor", "kernel"] {
        let (b, t) = (&baseline["machine"][key], &this["machine"][key]);
        if b != t {
            d.push(format!("{key}: {} -> {}", show(b), show(t)));
        }
    }
    d
}

/// The mean of a run's 1-minute load before and after it, where recorded.
fn load_of(run: &Value) -> Option<f64> {
    let m = &run["machine"];
    let l: Vec<f64> = ["load_before", "load_after"]
        .iter()
        .filter_map(|k| m[k][0].as_f64())
        .collect();
    (!l.is_empty()).then(|| l.iter().sum::<f64>() / l.len() as f64)
}

/// Where the machine was much busier in one run than in the other (the 1-minute load
/// averages differ by more than one core's worth and by more than a quarter): the two loads.
/// On lavapipe a busier machine is slower frames, whatever the code.
pub fn load_differs(baseline: &Value, this: &Value) -> Option<(f64, f64)> {
    let (b, t) = (load_of(baseline)?, load_of(this)?);
    ((b - t).abs() > 1.0f64.max(0.25 * b.max(t))).then_some((b, t))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn old_run() -> Value {
        json!({"device": "llvmpipe", "driver": "Mesa 22.3.6"})
    }

    #[test]
    fn reads_the_kernels_formats() {
        assert_eq!(
            parse_load("1.57 1.85 2.03 3/142 31682\n"),
            Some([1.57, 1.85, 2.03])
        );
        assert_eq!(parse_load("1.5 x"), None);
        let x86 = "processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 7B13\n";
        assert_eq!(cpu_model(x86).as_deref(), Some("AMD EPYC 7B13"));
        let arm = "processor\t: 0\nBogoMIPS\t: 50.00\nCPU part\t: 0xd0c\n";
        assert_eq!(cpu_model(arm).as_deref(), Some("0xd0c"));
        assert_eq!(cpu_model(""), None);
    }

    #[test]
    fn another_machine_or_driver_is_named_field_by_field() {
        let m = |cpu: &str, cores: u32| json!({"cpu": cpu, "cores": cores, "governor": null, "kernel": "6.1"});
        let run = |driver: &str, machine: Value| json!({"device": "llvmpipe", "driver": driver, "machine": machine});
        let a = run("Mesa 22.3.6", m("EPYC", 2));
        assert!(differences(&a, &a).is_empty());
        // The load is not compared: it changes from run to run on one machine.
        let mut loaded = a.clone();
        loaded["machine"]["load_before"] = json!([9.0, 9.0, 9.0]);
        assert!(differences(&loaded, &a).is_empty());
        let b = run("Mesa 23.1.0", m("EPYC", 16));
        assert_eq!(
            differences(&a, &b),
            [
                "driver: \"Mesa 22.3.6\" -> \"Mesa 23.1.0\"",
                "cores: 2 -> 16"
            ]
        );
        let at = |l: f64| json!({"machine": {"load_before": [l, 0.0, 0.0], "load_after": [l, 0.0, 0.0]}});
        assert_eq!(load_differs(&at(2.0), &at(10.0)), Some((2.0, 10.0)));
        assert_eq!(load_differs(&at(2.0), &at(2.8)), None);
        assert_eq!(load_differs(&at(8.0), &at(10.0)), None);
        assert_eq!(load_differs(&old_run(), &at(10.0)), None);
        let old = old_run();
        assert_eq!(
            differences(&old, &a),
            ["machine: not recorded in the baseline"]
        );
    }
}
