//! GLSL to SPIR-V through naga: its GLSL front end, validator and SPIR-V back end with the
//! options specula uses. Shared by build.rs (which includes this file with `#[path]`, so it
//! may use only naga and std) and the run-time compiler of specialized shaders
//! (`shader_compile`), so both translate the same way; each formats the errors for its reader.

/// Which of naga's steps failed, with naga's own error.
pub enum Error {
    Parse(naga::front::glsl::ParseErrors),
    Validate(Box<naga::WithSpan<naga::valid::ValidationError>>),
    Write(naga::back::spv::Error),
}

/// `source` (its includes expanded) as SPIR-V words for `stage`, with `defines` set.
pub fn translate(
    source: &str,
    stage: naga::ShaderStage,
    defines: impl IntoIterator<Item = (String, String)>,
) -> Result<Vec<u32>, Error> {
    let mut options = naga::front::glsl::Options::from(stage);
    options.defines = defines.into_iter().collect();
    let module = naga::front::glsl::Frontend::default()
        .parse(&options, source)
        .map_err(Error::Parse)?;
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .map_err(Error::Validate)?;
    let options = naga::back::spv::Options {
        lang_version: (1, 3),
        // Empty flags: the default ADJUST_COORDINATE_SPACE flips y for another API's clip space.
        flags: naga::back::spv::WriterFlags::empty(),
        ..Default::default()
    };
    let pipeline = naga::back::spv::PipelineOptions {
        shader_stage: stage,
        entry_point: "main".into(),
    };
    naga::back::spv::write_vec(&module, &info, &options, Some(&pipeline)).map_err(Error::Write)
}
