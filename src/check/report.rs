//! The reports of a run: results.json (what `--merge` reads), results.csv, junit.xml and a
//! self-contained index.html (images embedded as base64 PNG data URIs), failures first.

use super::{CaseResult, Outcome, RunRecord};
use anyhow::{Context as _, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Severity order for the report: unexpected crashes, validation, failures, unexpected
/// passes; then flakes, expected failures, skips, passes.
fn rank(c: &CaseResult) -> u8 {
    if c.unexpected() {
        return match c.outcome {
            Outcome::Crash | Outcome::Error => 0,
            Outcome::Validation => 1,
            Outcome::Fail => 2,
            _ => 3,
        };
    }
    match c.outcome {
        Outcome::Flake => 4,
        o if o.is_failure() => 5,
        Outcome::Skip => 6,
        _ => 7,
    }
}

/// The cases in report order.
pub fn ordered(cases: &[CaseResult]) -> Vec<&CaseResult> {
    let mut v: Vec<&CaseResult> = cases.iter().collect();
    v.sort_by(|a, b| rank(a).cmp(&rank(b)).then(a.name.cmp(&b.name)));
    v
}

/// The label a person reads: the outcome, with what the known failures made of it.
pub fn label(c: &CaseResult) -> String {
    let mut s = c.outcome.as_str().to_string();
    if c.expected {
        s += " (expected)";
    }
    if c.unexpected_pass {
        s = "unexpected pass".into();
    }
    if c.blessed {
        s += " (blessed)";
    }
    s
}

pub fn write_all(
    r: &RunRecord,
    dir: &Path,
    junit: Option<&Path>,
    csv: Option<&Path>,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let put = |p: &Path, s: &str| {
        crate::image_io::write_bytes_atomic(p, s.as_bytes())
            .with_context(|| format!("cannot write {}", p.display()))
    };
    put(&dir.join("results.json"), &serde_json::to_string_pretty(r)?)?;
    let c = csv_text(r);
    put(&dir.join("results.csv"), &c)?;
    if let Some(p) = csv {
        put(p, &c)?;
    }
    let j = junit_text(r);
    put(&dir.join("junit.xml"), &j)?;
    if let Some(p) = junit {
        put(p, &j)?;
    }
    put(&dir.join("index.html"), &html(r, &dir.join("images")))?;
    Ok(())
}

/// Print the summary; the exit status (1 when anything unexpected happened).
pub fn summarise(r: &RunRecord, dir: &Path) -> u8 {
    let count = |o: Outcome| r.cases.iter().filter(|c| c.outcome == o).count();
    let unexpected = r.cases.iter().filter(|c| c.unexpected()).count();
    println!(
        "{}: {} cases on {} in {:.1} s (jobs {}): {} pass, {} fail, {} crash, {} error, {} validation, {} flake, {} skip; {} unexpected",
        r.suite,
        r.cases.len(),
        r.device,
        r.wall_s,
        r.jobs,
        count(Outcome::Pass),
        count(Outcome::Fail),
        count(Outcome::Crash),
        count(Outcome::Error),
        count(Outcome::Validation),
        count(Outcome::Flake),
        count(Outcome::Skip),
        unexpected
    );
    for c in ordered(&r.cases) {
        if c.unexpected() {
            println!("  {} {}: {}", label(c), c.name, c.message);
        }
    }
    println!("report: {}", dir.join("index.html").display());
    if let Some(b) = &r.bless_command {
        println!("to bless the failing or missing goldens: {b}");
    }
    u8::from(unexpected > 0)
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x}"))
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

pub fn csv_text(r: &RunRecord) -> String {
    let mut s = String::from(
        "case,outcome,expected,unexpected,message,entry,mean_flip,max_mean_flip,percentile,percentile_value,percentile_limit,pixels_over,delta,max_pixels,hash,expected_hash,gpu_ms,wall_s,attempts,device\n",
    );
    for c in &r.cases {
        let f = c.figures.as_ref();
        let l = c.limits.as_ref();
        let row = [
            c.name.clone(),
            label(c),
            c.expected.to_string(),
            c.unexpected().to_string(),
            c.message.clone(),
            c.entry.clone(),
            opt(f.map(|f| f.mean_flip)),
            opt(l.and_then(|l| l.max_mean_flip)),
            opt(l.and_then(|l| l.percentile.map(|p| p.0))),
            opt(f.and_then(|f| f.percentile)),
            opt(l.and_then(|l| l.percentile.map(|p| p.1))),
            f.map_or(String::new(), |f| f.pixels_over.to_string()),
            opt(f.map(|f| f.delta)),
            l.and_then(|l| l.max_pixels)
                .map_or(String::new(), |p| p.to_string()),
            c.hash.clone().unwrap_or_default(),
            c.expected_hash.clone().unwrap_or_default(),
            opt(c.gpu_ms),
            format!("{:.3}", c.wall_s),
            c.attempts.to_string(),
            r.device.clone(),
        ];
        let row: Vec<String> = row.iter().map(|x| csv_field(x)).collect();
        s += &row.join(",");
        s.push('\n');
    }
    s
}

pub fn xml_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c if (c as u32) < 0x20 && c != '\n' && c != '\t' => o.push(' '),
            c => o.push(c),
        }
    }
    o
}

pub fn junit_text(r: &RunRecord) -> String {
    let failures = r
        .cases
        .iter()
        .filter(|c| {
            c.unexpected()
                && !matches!(
                    c.outcome,
                    Outcome::Crash | Outcome::Error | Outcome::Validation
                )
        })
        .count();
    let errors = r
        .cases
        .iter()
        .filter(|c| {
            c.unexpected()
                && matches!(
                    c.outcome,
                    Outcome::Crash | Outcome::Error | Outcome::Validation
                )
        })
        .count();
    let skipped = r
        .cases
        .iter()
        .filter(|c| !c.unexpected() && (c.outcome == Outcome::Skip || c.expected || c.blessed))
        .count();
    let name = xml_escape(&r.suite);
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        s,
        "<testsuites name=\"{name}\" tests=\"{}\" failures=\"{failures}\" errors=\"{errors}\" skipped=\"{skipped}\" time=\"{:.3}\">",
        r.cases.len(),
        r.wall_s
    );
    let _ = writeln!(
        s,
        "  <testsuite name=\"{name}\" tests=\"{}\" failures=\"{failures}\" errors=\"{errors}\" skipped=\"{skipped}\" time=\"{:.3}\" hostname=\"{}\">",
        r.cases.len(),
        r.wall_s,
        xml_escape(&r.device)
    );
    for c in &r.cases {
        let _ = write!(
            s,
            "    <testcase classname=\"{name}\" name=\"{}\" time=\"{:.3}\"",
            xml_escape(&c.name),
            c.wall_s
        );
        let msg = xml_escape(&c.message);
        let body = if c.unexpected() {
            match c.outcome {
                Outcome::Crash | Outcome::Error | Outcome::Validation => format!(
                    "<error type=\"{}\" message=\"{msg}\">{msg}</error>",
                    c.outcome.as_str()
                ),
                _ if c.unexpected_pass => {
                    format!("<failure type=\"unexpected-pass\" message=\"{msg}\">{msg}</failure>")
                }
                _ => format!("<failure type=\"fail\" message=\"{msg}\">{msg}</failure>"),
            }
        } else if c.outcome == Outcome::Skip || c.expected || c.blessed {
            format!("<skipped message=\"{msg}\"/>")
        } else if c.outcome == Outcome::Flake {
            format!("<system-out>flake: {msg}</system-out>")
        } else {
            String::new()
        };
        if body.is_empty() {
            s += "/>\n";
        } else {
            let _ = writeln!(s, ">{body}</testcase>");
        }
    }
    s += "  </testsuite>\n</testsuites>\n";
    s
}

/// Standard base64 with padding.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut o = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for ch in bytes.chunks(3) {
        let b = [ch[0], *ch.get(1).unwrap_or(&0), *ch.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        o.push(A[(n >> 18) as usize & 63] as char);
        o.push(A[(n >> 12) as usize & 63] as char);
        o.push(if ch.len() > 1 {
            A[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        o.push(if ch.len() > 2 {
            A[n as usize & 63] as char
        } else {
            '='
        });
    }
    o
}

/// The largest image file a report embeds or a merge copies (a 16384x16384 RGBA8 PNG
/// stored without compression, and its chunks).
pub const MAX_REPORT_IMAGE_BYTES: u64 = 3 << 29;
/// The largest results.json `--merge` reads.
pub const MAX_RESULTS_BYTES: u64 = 256 << 20;

fn data_uri(images: &Path, name: &Option<String>) -> Option<String> {
    let name = name
        .as_ref()
        .filter(|n| crate::image_io::is_plain_file_name(n))?;
    let bytes =
        crate::image_io::read_input(&images.join(name), MAX_REPORT_IMAGE_BYTES, "report image")
            .ok()?;
    Some(format!("data:image/png;base64,{}", base64(&bytes)))
}

const STYLE: &str = "body{font:14px system-ui,sans-serif;margin:1.5em;background:#fafafa;color:#222}\
h1{font-size:1.4em}.case{background:#fff;border:1px solid #ddd;border-left:6px solid #8c8;margin:0 0 1em;padding:.6em 1em}\
.case.bad{border-left-color:#d33}.case.flake{border-left-color:#e90}.case.known,.case.skip{border-left-color:#aaa}\
.case h2{font-size:1.1em;margin:.2em 0}.badge{display:inline-block;padding:0 .5em;border-radius:3px;color:#fff;background:#5a5;margin-right:.5em;font-size:.85em}\
.bad .badge{background:#c22}.flake .badge{background:#d80}.known .badge,.skip .badge{background:#888}\
.msg{font-family:monospace;white-space:pre-wrap;margin:.3em 0}table{border-collapse:collapse;margin:.4em 0}\
td,th{border:1px solid #ddd;padding:2px 8px;text-align:right}th{background:#f0f0f0}td.over{color:#c22;font-weight:bold}\
.images{display:flex;gap:12px;flex-wrap:wrap}figure{margin:0}figcaption{font-size:.85em;color:#555}\
img{image-rendering:pixelated;max-width:480px;border:1px solid #ccc;background:repeating-conic-gradient(#ddd 0 25%,#fff 0 50%) 0 0/16px 16px}\
img.swap{cursor:pointer}pre{background:#eee;padding:.5em;overflow-x:auto}.meta{color:#555}";

const SCRIPT: &str = "document.querySelectorAll('img.swap').forEach(function(i){\
var a=i.getAttribute('data-actual'),g=i.getAttribute('data-golden'),cap=i.parentNode.querySelector('figcaption');\
function show(x){i.src=x?g:a;i.setAttribute('data-showing',x?'golden':'actual');if(cap)cap.textContent=(x?'golden':'actual')+' (hover or click to swap)';}\
var pinned=false;i.addEventListener('mouseenter',function(){show(!pinned)});i.addEventListener('mouseleave',function(){show(pinned)});\
i.addEventListener('click',function(){pinned=!pinned;show(pinned)});});\
window.addEventListener('load',function(){var ok=0,bad=0;document.querySelectorAll('img').forEach(function(i){\
if(i.complete&&i.naturalWidth>0)ok++;else bad++;});document.body.setAttribute('data-images-loaded',ok);\
document.body.setAttribute('data-images-broken',bad);});";

fn figures_table(c: &CaseResult) -> String {
    let mut t = String::from(
        "<table class=\"figures\"><tr><th>measure</th><th>value</th><th>limit</th></tr>",
    );
    let row = |t: &mut String, what: &str, v: String, lim: Option<String>, over: bool| {
        let _ = write!(
            t,
            "<tr><th>{}</th><td class=\"{}\">{}</td><td>{}</td></tr>",
            xml_escape(what),
            if over { "over" } else { "" },
            xml_escape(&v),
            xml_escape(&lim.unwrap_or_else(|| "-".into()))
        );
    };
    if let Some(f) = &c.figures {
        let l = c.limits.unwrap_or_default();
        row(
            &mut t,
            "mean FLIP",
            format!("{:.5}", f.mean_flip),
            l.max_mean_flip.map(|m| format!("<= {m}")),
            l.max_mean_flip.is_some_and(|m| f.mean_flip > m),
        );
        if let (Some((p, lim)), Some(v)) = (l.percentile, f.percentile) {
            row(
                &mut t,
                &format!("p{p} FLIP"),
                format!("{v:.5}"),
                Some(format!("<= {lim}")),
                v > lim,
            );
        }
        row(
            &mut t,
            &format!("pixels over FLIP {}", f.delta),
            format!("{} of {}", f.pixels_over, f.pixels),
            l.max_pixels.map(|m| format!("<= {m}")),
            l.max_pixels
                .is_some_and(|m| f.pixels_over > m.allowed(f.pixels)),
        );
        row(&mut t, "RMSE", format!("{:.5}", f.rmse), None, false);
    }
    if let Some(h) = &c.hash {
        let over = c.expected_hash.as_ref().is_some_and(|e| e != h);
        row(
            &mut t,
            "hash (8-bit)",
            h.clone(),
            c.expected_hash.clone(),
            over,
        );
    }
    if let Some(g) = c.gpu_ms {
        row(&mut t, "GPU ms", format!("{g:.2}"), None, false);
    }
    row(
        &mut t,
        "wall s",
        format!("{:.2} ({} attempt(s))", c.wall_s, c.attempts),
        None,
        false,
    );
    t += "</table>";
    t
}

/// What made the golden: device, driver, software and revision from its text chunks, each
/// "unknown" where the golden does not say (one blessed before goldens carried it).
pub fn provenance_line(p: &std::collections::BTreeMap<String, String>) -> String {
    let get = |k: &str| {
        p.get(k)
            .filter(|v| !v.is_empty())
            .map_or("unknown".to_string(), |v| xml_escape(v))
    };
    format!(
        "<p class=\"meta provenance\" data-known=\"{}\">golden made by: device <b>{}</b>, driver {}, software {}, revision {}</p>",
        !p.is_empty(),
        get("device"),
        get("driver"),
        get("software"),
        get("revision"),
    )
}

pub fn html(r: &RunRecord, images: &Path) -> String {
    let mut h = String::new();
    let title = format!("specula check: {}", r.suite);
    let count = |o: Outcome| r.cases.iter().filter(|c| c.outcome == o).count();
    let unexpected = r.cases.iter().filter(|c| c.unexpected()).count();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head><body>\n<h1>{}</h1>\n",
        xml_escape(&title),
        xml_escape(&title)
    );
    let _ = writeln!(
        h,
        "<p class=\"meta\">device <b>{}</b> (driver {}); {} cases in {:.1} s with {} job(s){}. GPU times are indicative when jobs share the cores.</p>",
        xml_escape(&r.device),
        xml_escape(&r.driver),
        r.cases.len(),
        r.wall_s,
        r.jobs,
        r.shard.as_ref().map_or(String::new(), |s| format!(", shard {}", xml_escape(s)))
    );
    let _ = writeln!(
        h,
        "<p id=\"summary\"><b>{unexpected} unexpected</b>: {} pass, {} fail, {} crash, {} error, {} validation, {} flake, {} skip</p>",
        count(Outcome::Pass),
        count(Outcome::Fail),
        count(Outcome::Crash),
        count(Outcome::Error),
        count(Outcome::Validation),
        count(Outcome::Flake),
        count(Outcome::Skip)
    );
    if let Some(b) = &r.bless_command {
        let _ = writeln!(
            h,
            "<p>To bless the failing or missing goldens (never under CI=true):</p><pre id=\"bless\">{}</pre>",
            xml_escape(b)
        );
    }
    for c in ordered(&r.cases) {
        let class = if c.unexpected() {
            "bad"
        } else if c.outcome == Outcome::Flake {
            "flake"
        } else if c.outcome == Outcome::Skip {
            "skip"
        } else if c.outcome.is_failure() {
            "known"
        } else {
            "good"
        };
        let _ = write!(
            h,
            "<div class=\"case {class}\" id=\"case-{n}\" data-case=\"{n}\" data-outcome=\"{}\"><h2><span class=\"badge\">{}</span>{n}</h2>",
            c.outcome.as_str(),
            xml_escape(&label(c)),
            n = xml_escape(&c.name)
        );
        if !c.message.is_empty() {
            let _ = write!(h, "<p class=\"msg\">{}</p>", xml_escape(&c.message));
        }
        if !c.entry.is_empty() {
            let _ = write!(
                h,
                "<p class=\"meta\">expectation: {}{}{}</p>",
                xml_escape(&c.entry),
                c.golden_path
                    .as_ref()
                    .map_or(String::new(), |g| format!(", golden {}", xml_escape(g))),
                c.bless_to
                    .as_ref()
                    .filter(|b| Some(*b) != c.golden_path.as_ref())
                    .map_or(String::new(), |b| format!(
                        "; --bless writes {}",
                        xml_escape(b)
                    ))
            );
        }
        h += &figures_table(c);
        if let Some(p) = &c.golden_provenance {
            h += &provenance_line(p);
        }
        let actual = data_uri(images, &c.actual);
        let golden = data_uri(images, &c.golden);
        let heat = data_uri(images, &c.heat);
        if actual.is_some() || golden.is_some() {
            h += "<div class=\"images\">";
            if let Some(a) = &actual {
                match &golden {
                    Some(g) => {
                        let _ = write!(
                            h,
                            "<figure><img class=\"swap actual\" alt=\"actual\" src=\"{a}\" data-actual=\"{a}\" data-golden=\"{g}\" data-showing=\"actual\"><figcaption>actual (hover or click to swap)</figcaption></figure>"
                        );
                    }
                    None => {
                        let _ = write!(h, "<figure><img class=\"actual\" alt=\"actual\" src=\"{a}\"><figcaption>actual</figcaption></figure>");
                    }
                }
            }
            if let Some(g) = &golden {
                let _ = write!(h, "<figure><img class=\"golden\" alt=\"golden\" src=\"{g}\"><figcaption>golden</figcaption></figure>");
            }
            if let Some(f) = &heat {
                let _ = write!(h, "<figure><img class=\"heat\" alt=\"FLIP heat map\" src=\"{f}\"><figcaption>FLIP heat map</figcaption></figure>");
            }
            h += "</div>";
        }
        h += "</div>\n";
    }
    let _ = write!(h, "<script>{SCRIPT}</script>\n</body></html>\n");
    h
}

/// `specula check --merge DIR...`: join the shards' results into one report.
pub fn merge(dirs: &[PathBuf], out: &Path, junit: Option<&Path>, csv: Option<&Path>) -> Result<u8> {
    let mut runs: Vec<RunRecord> = Vec::new();
    for d in dirs {
        let p = d.join("results.json");
        let text = crate::image_io::read_input_text(&p, MAX_RESULTS_BYTES, "check result")
            .map_err(|e| crate::InputError(format!("--merge: cannot read {}: {e}", p.display())))?;
        let r: RunRecord = serde_json::from_str(&text).map_err(|e| {
            crate::InputError(format!(
                "--merge: {}: not a specula check result: {e}",
                p.display()
            ))
        })?;
        // Image names come from another run: plain names under its own images/ only.
        for c in &r.cases {
            for (field, img) in [
                ("actual", &c.actual),
                ("golden", &c.golden),
                ("heat", &c.heat),
            ] {
                if let Some(n) = img
                    .as_ref()
                    .filter(|n| !crate::image_io::is_plain_file_name(n))
                {
                    return Err(crate::InputError(format!(
                        "--merge: {}: case {:?}: {field} {n:?} is not a plain file name in its images/ directory",
                        p.display(),
                        c.name
                    ))
                    .into());
                }
            }
        }
        runs.push(r);
    }
    let inputs: Vec<PathBuf> = dirs.iter().map(|d| d.join("results.json")).collect();
    super::refuse_overwrite("--junit", junit, &inputs)?;
    super::refuse_overwrite("--csv", csv, &inputs)?;
    super::check_output_file("--junit", junit)?;
    super::check_output_file("--csv", csv)?;
    let out_images = super::prepare_report_dir(out)?;
    let mut cases: Vec<CaseResult> = Vec::new();
    // Names seen: one lookup a case (a scan of `cases` made a large merge quadratic).
    let mut seen: std::collections::HashSet<String> = std::collections::HashSet::new();
    for (d, r) in dirs.iter().zip(&runs) {
        for c in &r.cases {
            if !seen.insert(c.name.clone()) {
                return Err(crate::InputError(format!(
                    "--merge: case {:?} is in more than one of the directories (the same shard twice?)",
                    c.name
                ))
                .into());
            }
            for img in [&c.actual, &c.golden, &c.heat].into_iter().flatten() {
                let from = d.join("images").join(img);
                let to = out_images.join(img);
                let same = from
                    .canonicalize()
                    .ok()
                    .is_some_and(|f| to.canonicalize().ok() == Some(f));
                let linked =
                    std::fs::symlink_metadata(&from).is_ok_and(|m| m.file_type().is_symlink());
                if linked {
                    return Err(crate::InputError(format!(
                        "--merge: {}: a symbolic link; a result's images are plain files",
                        from.display()
                    ))
                    .into());
                }
                if from.exists() && !same {
                    let bytes =
                        crate::image_io::read_input(&from, MAX_REPORT_IMAGE_BYTES, "report image")
                            .map_err(|e| {
                                crate::InputError(format!(
                                    "--merge: cannot read {}: {e}",
                                    from.display()
                                ))
                            })?;
                    crate::image_io::write_bytes_atomic(&to, &bytes)
                        .with_context(|| format!("cannot copy {}", from.display()))?;
                }
            }
            cases.push(c.clone());
        }
    }
    let first = &runs[0];
    let mut devices: Vec<&str> = runs.iter().map(|r| r.device.as_str()).collect();
    devices.dedup();
    let bless: Vec<&str> = runs
        .iter()
        .filter_map(|r| r.bless_command.as_deref())
        .collect();
    let record = RunRecord {
        suite: first.suite.clone(),
        suite_path: first.suite_path.clone(),
        device: devices.join(", "),
        driver: first.driver.clone(),
        jobs: runs.iter().map(|r| r.jobs).sum(),
        shard: Some(format!(
            "merged {}: {}",
            runs.len(),
            runs.iter()
                .map(|r| r.shard.clone().unwrap_or_else(|| "all".into()))
                .collect::<Vec<_>>()
                .join(" ")
        )),
        // The shards ran side by side: the slowest one is the wall time.
        wall_s: runs.iter().map(|r| r.wall_s).fold(0.0, f64::max),
        cases,
        bless_command: (!bless.is_empty()).then(|| bless.join(" ; ")),
    };
    write_all(&record, out, junit, csv)?;
    Ok(summarise(&record, out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_of_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
        assert_eq!(base64(&[0xff, 0xfe, 0x00]), "//4A");
    }

    #[test]
    fn escapes() {
        assert_eq!(
            xml_escape("a<b & \"c\"'"),
            "a&lt;b &amp; &quot;c&quot;&#39;"
        );
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
        assert_eq!(csv_field("plain"), "plain");
    }

    fn case(name: &str, o: Outcome) -> CaseResult {
        CaseResult::new(name, o, "m")
    }

    #[test]
    fn failures_come_first_and_junit_names_them() {
        let mut known = case("k", Outcome::Fail);
        known.expected = true;
        let mut up = case("u", Outcome::Pass);
        up.unexpected_pass = true;
        let r = RunRecord {
            suite: "s".into(),
            suite_path: "s.toml".into(),
            device: "d".into(),
            driver: "dr".into(),
            jobs: 1,
            shard: None,
            wall_s: 1.0,
            cases: vec![
                case("a", Outcome::Pass),
                case("b", Outcome::Fail),
                known,
                case("c", Outcome::Skip),
                case("d", Outcome::Crash),
                up,
                case("e", Outcome::Flake),
                case("f", Outcome::Validation),
            ],
            bless_command: None,
        };
        let names: Vec<&str> = ordered(&r.cases).iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["d", "f", "b", "u", "e", "k", "c", "a"]);
        let j = junit_text(&r);
        assert!(
            j.contains("failures=\"2\" errors=\"2\" skipped=\"2\""),
            "{j}"
        );
        assert!(
            j.contains("name=\"b\" time=\"0.000\"><failure type=\"fail\""),
            "{j}"
        );
        assert!(
            j.contains("name=\"d\" time=\"0.000\"><error type=\"crash\""),
            "{j}"
        );
        assert!(j.contains("name=\"a\" time=\"0.000\"/>"), "{j}");
        assert!(j.contains("name=\"k\" time=\"0.000\"><skipped"), "{j}");
        let csv = csv_text(&r);
        assert_eq!(csv.lines().count(), 9);
        assert!(csv.contains("\nk,fail (expected),true,false,m,"), "{csv}");
        let html = html(&r, Path::new("/nonexistent"));
        let first = html.find("id=\"case-").unwrap();
        assert!(html[first..].starts_with("id=\"case-d\""));
    }
}
