//! Every SPIR-V module build.rs emits, and a spread of the shading variants compiled at run
//! time, passes spirv-val for Vulkan 1.3.

#[test]
fn every_module_passes_spirv_val() {
    if std::process::Command::new("spirv-val")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!("skipped: spirv-val is not installed (apt-get install spirv-tools)");
        return;
    }
    assert!(!specula::shaders::ALL.is_empty());
    let dir = std::env::temp_dir().join(format!("specula-spirv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut failures = Vec::new();
    let mut modules: Vec<(String, Vec<u8>)> = specula::shaders::ALL
        .iter()
        .map(|(n, s)| (n.to_string(), s.to_vec()))
        .collect();
    for (k, v) in specula::passes::shade::variant::ShadeVariant::spread(24)
        .iter()
        .enumerate()
    {
        let (vert, frag) = v.modules().unwrap();
        modules.push((format!("shade.vert variant {k}"), vert.to_vec()));
        modules.push((format!("shade.frag variant {k}"), frag.to_vec()));
    }
    for (name, spv) in &modules {
        let path = dir.join(format!("{name}.spv"));
        std::fs::write(&path, spv).unwrap();
        let out = std::process::Command::new("spirv-val")
            .args(["--target-env", "vulkan1.3"])
            .arg(&path)
            .output()
            .unwrap();
        if !out.status.success() {
            failures.push(format!("{name}: {}", String::from_utf8_lossy(&out.stderr)));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        failures.is_empty(),
        "spirv-val failed:\n{}",
        failures.join("\n")
    );
}
