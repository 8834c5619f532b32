//! The process's environment, read in one place: every `SPECULA_*` variable (and `CI`,
//! `DISPLAY`) the library looks at is a field here, read once by [`Config::from_env`] and
//! reached through [`Config::get`]. Nothing else in `src` calls `std::env::var` (but a unit
//! test of `image_io`, which another change owns, still reads `SPECULA_DATA` itself).
//!
//! - User-facing: `SPECULA_DEVICE`, `SPECULA_DEVICE_MEMORY`, `SPECULA_DATA`, `SPECULA_VALIDATE`
//!   (and `SPECULA_REFERENCE_FACTOR` for `bench --filters`).
//! - CI systems' own, for `check --shard auto`: `CI_NODE_INDEX`, `CI_NODE_TOTAL` (GitLab's
//!   `parallel:`, 1-based) and `JOB_COMPLETION_INDEX` (a Kubernetes Indexed Job, 0-based),
//!   kept as text and checked by `check::shard_from`.
//! - Comparison switches (render the same picture another way, to compare):
//!   `SPECULA_MIP_FALLBACK`, `SPECULA_ACCUM_PINGPONG`, `SPECULA_DEPTH_PRE_PASS`,
//!   `SPECULA_NATIVE_NOPERSPECTIVE`.
//! - Test hooks, live only where `debug_assertions` is on (the dev and test profiles the test
//!   suite runs): `SPECULA_FAIL_ALLOCATION`, `SPECULA_CHECK_INJECT`, `SPECULA_READBACK_BAND`,
//!   `SPECULA_PLOT_DIR`. A release build does not read them: they do nothing there.
//!
//! Values that need checking keep their raw text here and are refused where they are used,
//! with the one line (exit status 2) they always had: `SPECULA_DEVICE_MEMORY`
//! (`frame::memory::heap_override`) and `SPECULA_REFERENCE_FACTOR` (bounded by the scene's
//! output size, in `bench`).

use std::ffi::OsString;
use std::path::PathBuf;
use std::sync::OnceLock;

/// Whether this build reads the test hooks (`cfg(debug_assertions)`).
pub const TEST_HOOKS: bool = cfg!(debug_assertions);

/// The environment, as the library uses it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Config {
    /// `SPECULA_VALIDATE=1`: the Khronos validation layer with synchronization validation.
    pub validate: bool,
    /// `SPECULA_DEVICE=NAME`: the device whose name contains this (empty: unset).
    pub device: Option<String>,
    /// `SPECULA_DEVICE_MEMORY=MiB`, as given (checked by `frame::memory::heap_override`).
    pub device_memory: Option<OsString>,
    /// `SPECULA_DATA=DIR`: the shared test data, over a suite's `data_dir`.
    pub data: Option<PathBuf>,
    /// `SPECULA_REFERENCE_FACTOR=N`, as given (checked against the scene by `bench`).
    pub reference_factor: Option<OsString>,
    /// `SPECULA_MIP_FALLBACK=1`: mips by the CPU box filter even where linear blits work.
    pub mip_fallback: bool,
    /// `SPECULA_ACCUM_PINGPONG=1`: accumulation samples summed by add passes.
    pub accum_pingpong: bool,
    /// `SPECULA_DEPTH_PRE_PASS=1`: every accumulation sample keeps its depth pre-pass.
    pub depth_pre_pass: bool,
    /// `SPECULA_NATIVE_NOPERSPECTIVE=1`: affine varyings as the driver's `noperspective`.
    pub native_noperspective: bool,
    /// `CI=true`: `check --bless` refuses to bless.
    pub ci: bool,
    /// `DISPLAY` (empty: unset): `view` needs one.
    pub display: String,
    /// `CI_NODE_INDEX`, `CI_NODE_TOTAL`, `JOB_COMPLETION_INDEX`, as given (`check --shard auto`).
    pub ci_node_index: Option<String>,
    pub ci_node_total: Option<String>,
    pub job_completion_index: Option<String>,
    /// The test hooks (always empty in a release build).
    pub hooks: TestHooks,
}

/// Variables only the tests set. Read in debug builds only: a release build's are None.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TestHooks {
    /// `SPECULA_FAIL_ALLOCATION=N`: the Nth image or buffer allocation and every later one fail
    /// as out of device memory (`vk::memory`).
    pub fail_allocation: Option<u64>,
    /// `SPECULA_CHECK_INJECT=CASE:MODE,...`: `check`'s crash, flake and validation paths.
    pub check_inject: Option<String>,
    /// `SPECULA_READBACK_BAND=BYTES` (from 1): the output's readback staging buffer.
    pub readback_band: Option<u64>,
    /// `SPECULA_PLOT_DIR=DIR`: where the plot unit tests also write their SVGs.
    pub plot_dir: Option<PathBuf>,
}

impl Config {
    /// The process's configuration, read from the environment on first use.
    pub fn get() -> &'static Config {
        static CONFIG: OnceLock<Config> = OnceLock::new();
        CONFIG.get_or_init(Config::from_env)
    }

    /// Read the environment now.
    pub fn from_env() -> Self {
        Self::from_vars(|k| std::env::var_os(k))
    }

    /// The configuration that `var` (a variable's value, None when unset) gives.
    pub fn from_vars(var: impl Fn(&str) -> Option<OsString>) -> Self {
        let text = |k: &str| var(k).map(|v| v.to_string_lossy().into_owned());
        let on = |k: &str| text(k).is_some_and(|v| v == "1");
        Config {
            validate: on("SPECULA_VALIDATE"),
            device: text("SPECULA_DEVICE").filter(|s| !s.is_empty()),
            device_memory: var("SPECULA_DEVICE_MEMORY"),
            data: var("SPECULA_DATA").map(PathBuf::from),
            reference_factor: var("SPECULA_REFERENCE_FACTOR"),
            mip_fallback: on("SPECULA_MIP_FALLBACK"),
            accum_pingpong: on("SPECULA_ACCUM_PINGPONG"),
            depth_pre_pass: on("SPECULA_DEPTH_PRE_PASS"),
            native_noperspective: on("SPECULA_NATIVE_NOPERSPECTIVE"),
            ci: text("CI").is_some_and(|v| v == "true"),
            display: text("DISPLAY").unwrap_or_default(),
            ci_node_index: text("CI_NODE_INDEX"),
            ci_node_total: text("CI_NODE_TOTAL"),
            job_completion_index: text("JOB_COMPLETION_INDEX"),
            hooks: TestHooks::from_vars(&var),
        }
    }
}

impl TestHooks {
    #[cfg(debug_assertions)]
    fn from_vars(var: &impl Fn(&str) -> Option<OsString>) -> Self {
        let text = |k: &str| var(k).map(|v| v.to_string_lossy().into_owned());
        TestHooks {
            fail_allocation: text("SPECULA_FAIL_ALLOCATION").and_then(|v| v.parse().ok()),
            check_inject: text("SPECULA_CHECK_INJECT"),
            readback_band: text("SPECULA_READBACK_BAND")
                .and_then(|v| v.parse().ok())
                .filter(|&b| b > 0),
            plot_dir: var("SPECULA_PLOT_DIR").map(PathBuf::from),
        }
    }

    /// A release build reads no test hook.
    #[cfg(not(debug_assertions))]
    fn from_vars(_var: &impl Fn(&str) -> Option<OsString>) -> Self {
        TestHooks::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vars(set: &'static [(&'static str, &'static str)]) -> impl Fn(&str) -> Option<OsString> {
        move |k| {
            set.iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| OsString::from(v))
        }
    }

    #[test]
    fn nothing_set_is_the_default() {
        assert_eq!(Config::from_vars(|_| None), Config::default());
    }

    #[test]
    fn each_variable_is_read_into_its_field() {
        let c = Config::from_vars(vars(&[
            ("SPECULA_VALIDATE", "1"),
            ("SPECULA_DEVICE", "llvmpipe"),
            ("SPECULA_DEVICE_MEMORY", "64"),
            ("SPECULA_DATA", "/data"),
            ("SPECULA_REFERENCE_FACTOR", "4"),
            ("SPECULA_MIP_FALLBACK", "1"),
            ("SPECULA_ACCUM_PINGPONG", "1"),
            ("SPECULA_DEPTH_PRE_PASS", "1"),
            ("SPECULA_NATIVE_NOPERSPECTIVE", "1"),
            ("CI", "true"),
            ("DISPLAY", ":0"),
            ("CI_NODE_INDEX", "2"),
            ("CI_NODE_TOTAL", "3"),
            ("JOB_COMPLETION_INDEX", "0"),
            ("SPECULA_FAIL_ALLOCATION", "7"),
            ("SPECULA_CHECK_INJECT", "a:panic"),
            ("SPECULA_READBACK_BAND", "4000"),
            ("SPECULA_PLOT_DIR", "/plots"),
        ]));
        let want = Config {
            validate: true,
            device: Some("llvmpipe".into()),
            device_memory: Some("64".into()),
            data: Some("/data".into()),
            reference_factor: Some("4".into()),
            mip_fallback: true,
            accum_pingpong: true,
            depth_pre_pass: true,
            native_noperspective: true,
            ci: true,
            display: ":0".into(),
            ci_node_index: Some("2".into()),
            ci_node_total: Some("3".into()),
            job_completion_index: Some("0".into()),
            hooks: if TEST_HOOKS {
                TestHooks {
                    fail_allocation: Some(7),
                    check_inject: Some("a:panic".into()),
                    readback_band: Some(4000),
                    plot_dir: Some("/plots".into()),
                }
            } else {
                TestHooks::default()
            },
        };
        assert_eq!(c, want);
    }

    #[test]
    fn switches_are_on_only_at_one_and_bad_hooks_are_unset() {
        let c = Config::from_vars(vars(&[
            ("SPECULA_VALIDATE", "yes"),
            ("SPECULA_MIP_FALLBACK", "0"),
            ("SPECULA_DEVICE", ""),
            ("CI", "1"),
            ("SPECULA_FAIL_ALLOCATION", "many"),
            ("SPECULA_READBACK_BAND", "0"),
        ]));
        assert_eq!(c, Config::default());
    }

    /// The test suite runs where the hooks are live (the dev and test profiles).
    #[cfg(debug_assertions)]
    #[test]
    fn hooks_are_live_in_debug_builds() {
        let c = Config::from_vars(vars(&[("SPECULA_FAIL_ALLOCATION", "3")]));
        assert_eq!(c.hooks.fail_allocation, Some(3));
    }

    /// `cargo test --release --lib config::`: a release build reads no hook.
    #[cfg(not(debug_assertions))]
    #[test]
    fn hooks_are_compiled_out_in_release() {
        let c = Config::from_vars(vars(&[
            ("SPECULA_FAIL_ALLOCATION", "1"),
            ("SPECULA_CHECK_INJECT", "a:panic"),
            ("SPECULA_READBACK_BAND", "4000"),
            ("SPECULA_PLOT_DIR", "/plots"),
        ]));
        assert_eq!(c.hooks, TestHooks::default());
    }
}
