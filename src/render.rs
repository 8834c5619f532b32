//! A scene prepared on a device: its assets and features decided, its GPU scene uploaded
//! once, its frame compiled and the kept passes built, ready to run once (a render) or many
//! times (a benchmark).

use crate::assets::{self, Assets};
use crate::features::{DeviceCaps, Features, RenderOptions};
use crate::frame::{self, memory, FrameLayout};
use crate::gpu_scene::{DrawList, GpuScene};
use crate::graph::execute::FrameStats;
use crate::graph::{FrameDesc, Plan};
use crate::image_io::Rgba32f;
use crate::node::{NodeGraph, Prepared, SceneRes};
use crate::passes::output::decode_texels;
use crate::scene::{self, Scene};
use crate::vk::Gpu;
use crate::InputError;
use anyhow::Result;
use ash::vk;

pub struct Renderer<'g> {
    gpu: &'g Gpu,
    pub features: Features,
    /// The frame's images (its nodes went into `prepared`).
    pub layout: FrameLayout,
    prepared: Option<Prepared>,
    gpu_scene: Option<GpuScene>,
}

impl<'g> Renderer<'g> {
    pub fn new(gpu: &'g Gpu, scene: &Scene) -> Result<Self> {
        let assets = assets::load(scene)?;
        Self::with_options(gpu, scene, &assets, RenderOptions::from_env())
    }

    /// With assets loaded (and perhaps changed) by the caller, and the environment's options.
    pub fn with_assets(gpu: &'g Gpu, scene: &Scene, assets: &Assets) -> Result<Self> {
        Self::with_options(gpu, scene, assets, RenderOptions::from_env())
    }

    pub fn with_options(
        gpu: &'g Gpu,
        scene: &Scene,
        assets: &Assets,
        options: RenderOptions,
    ) -> Result<Self> {
        Self::with_frame(gpu, scene, assets, options, |_, _| {})
    }

    /// [`Renderer::with_options`], `extend` adding to the scene's frame before it is compiled
    /// (the view's present node and its external images).
    pub fn with_frame(
        gpu: &'g Gpu,
        scene: &Scene,
        assets: &Assets,
        options: RenderOptions,
        extend: impl FnOnce(&mut NodeGraph, &FrameLayout),
    ) -> Result<Self> {
        check_device(gpu, scene, assets)?;
        if !scene.composite.is_empty() {
            return Self::composite(gpu, scene, assets, options, extend);
        }
        let features = Features::decide(scene, assets, DeviceCaps::of(gpu, assets), options);
        let mut layout = frame::describe_for(scene, assets, &features);
        let mirrored: Vec<usize> = layout
            .mirrors
            .iter()
            .filter_map(|m| scene.objects[m.object].material)
            .collect();
        let draws = DrawList::new(scene, assets, &features, &layout.textures, &mirrored);
        let device = memory::estimate(scene, assets, &layout, &draws).ledger();
        memory::check(gpu, scene, &assets.ledger, &device)?;
        let gpu_scene =
            GpuScene::upload(gpu, assets, draws).map_err(|e| out_of_memory(scene, e))?;
        let graph = extended(&mut layout, extend);
        let res = SceneRes {
            scene,
            assets,
            features: &features,
            gpu_scene: &gpu_scene,
        };
        // On a failure the GPU scene is released as it drops.
        let prepared =
            Prepared::new(gpu, graph, Some(&res)).map_err(|e| out_of_memory(scene, e))?;
        Ok(Renderer {
            gpu,
            features,
            layout,
            prepared: Some(prepared),
            gpu_scene: Some(gpu_scene),
        })
    }

    /// A `[[composite]]` scene: its renders made once, then the frame that combines them
    /// (`frame::composite`).
    fn composite(
        gpu: &'g Gpu,
        scene: &Scene,
        assets: &Assets,
        options: RenderOptions,
        extend: impl FnOnce(&mut NodeGraph, &FrameLayout),
    ) -> Result<Self> {
        let accum = crate::passes::accumulate::ACCUM_FORMAT;
        if !crate::features::can_blend(gpu.format_features(accum)) {
            return Err(InputError(format!(
                "{}: composite: the device cannot blend into the RGBA32F accumulation image",
                scene.path.display()
            ))
            .into());
        }
        frame::composite::check(gpu, scene, assets)?;
        let renders = composite_renders(gpu, scene, options.clone())?;
        let features = Features::decide(scene, assets, DeviceCaps::of(gpu, assets), options);
        let mut layout = frame::composite::describe(scene, renders);
        let graph = extended(&mut layout, extend);
        let prepared = Prepared::new(gpu, graph, None).map_err(|e| out_of_memory(scene, e))?;
        Ok(Renderer {
            gpu,
            features,
            layout,
            prepared: Some(prepared),
            gpu_scene: None,
        })
    }

    fn prepared(&self) -> &Prepared {
        self.prepared.as_ref().expect("a prepared frame")
    }

    /// The compiled frame graph.
    pub fn desc(&self) -> &FrameDesc {
        &self.prepared().desc
    }

    pub fn plan(&self) -> &Plan {
        &self.prepared().plan
    }

    /// The steady frame's declaration and plan (every run after the first), where some pass
    /// runs once per scene.
    pub fn steady(&self) -> Option<&(FrameDesc, Plan)> {
        self.prepared().steady.as_ref()
    }

    /// The accumulation image this frame keeps outside the graph (a refinement frame's, which
    /// `view` and `render --tev` add their steps onto), with the usage both of its plans need.
    pub fn kept_accum(&self) -> Option<KeptAccum> {
        let desc = self.desc();
        let id = self.layout.accum.filter(|&i| desc.image(i).external)?;
        let mut usage = self.plan().images[id.0 as usize].usage;
        if let Some((_, plan)) = self.steady() {
            usage |= plan.images[id.0 as usize].usage;
        }
        let d = desc.image(id);
        Some(KeptAccum {
            id,
            format: d.format,
            size: (d.width, d.height),
            usage,
        })
    }

    /// Time `graph::compile` took for this frame, in microseconds.
    pub fn compile_us(&self) -> f64 {
        self.prepared().compile_us
    }

    /// Run the plan once.
    pub fn run(&self) -> Result<FrameStats> {
        self.prepared().run(self.gpu)
    }

    /// Run the plan once with `bindings`: its external images and semaphores.
    pub fn run_bound(&self, bindings: &crate::graph::execute::Bindings) -> Result<FrameStats> {
        self.prepared()
            .run_bound(self.gpu, bindings, usize::MAX, &mut |_, _| {})
    }

    /// Run the plan once in `chunk`-pass submissions, calling `progress(done, total)` after
    /// each (see [`crate::graph::execute::Executor::run_chunked`]).
    pub fn run_with_progress(
        &self,
        chunk: usize,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<FrameStats> {
        self.prepared().run_with_progress(self.gpu, chunk, progress)
    }

    /// The output as stored, after [`Renderer::run`]: the stored bits (sRGB-encoded,
    /// `R8G8B8A8_SRGB`) when the scene works on them, else the colour image; (format, width,
    /// height), the format's rows as [`Renderer::stored_row`] gives them.
    pub fn stored_format(&self) -> (vk::Format, u32, u32) {
        match self.layout.bits {
            Some(bits) => {
                let d = self.layout.desc.image(bits);
                (vk::Format::R8G8B8A8_SRGB, d.width, d.height)
            }
            None => {
                let d = self.layout.desc.image(self.layout.color);
                (d.format, d.width, d.height)
            }
        }
    }

    /// Row `y` of the stored output, after [`Renderer::run`]: the output is read back a band
    /// of rows at a time, so writers that go through it in order need no copy of the whole
    /// image.
    pub fn stored_row(&self, y: u32) -> Result<&[u8]> {
        let (format, width, _) = self.stored_format();
        let texel = crate::graph::format_texel_bytes(format).expect("an output format") as usize;
        let row = width as usize * texel;
        let (first, band) = self.prepared().read_rows(self.gpu, y)?;
        let start = (y - first) as usize * row;
        Ok(&band[start..start + row])
    }

    /// The output image as linear float, after [`Renderer::run`].
    pub fn read_output(&self) -> Result<Rgba32f> {
        let (format, width, height) = self.stored_format();
        let mut pixels = Vec::with_capacity(width as usize * height as usize);
        for y in 0..height {
            pixels.extend(decode_texels(format, width, 1, self.stored_row(y)?).pixels);
        }
        Ok(Rgba32f {
            width,
            height,
            pixels,
        })
    }

    /// The 8-bit output's stored bits (what the PNG holds), when the scene works on them
    /// (overlays); None otherwise.
    pub fn read_output_bits(&self) -> Option<crate::image_io::Rgba8> {
        self.layout.bits?;
        let (_, width, height) = self.stored_format();
        let mut pixels = Vec::with_capacity(width as usize * height as usize);
        for y in 0..height {
            // Only a lost device fails here (the bits' band is read like any other).
            let row = self.stored_row(y).expect("reading the output back");
            pixels.extend(row.chunks_exact(4).map(|p| [p[0], p[1], p[2], p[3]]));
        }
        Some(crate::image_io::Rgba8 {
            width,
            height,
            pixels,
        })
    }

    /// The scene's draw list and meshes, shared by every pass that draws objects.
    pub fn gpu_scene(&self) -> &GpuScene {
        self.gpu_scene.as_ref().expect("a GPU scene")
    }

    /// Image memory the plan allocated, in bytes.
    pub fn image_bytes(&self) -> u64 {
        self.prepared().image_bytes()
    }
}

/// The nodes of `layout` as a graph, with what `extend` adds (its declaration kept in
/// `layout` too, for the callers that read it).
fn extended(
    layout: &mut FrameLayout,
    extend: impl FnOnce(&mut NodeGraph, &FrameLayout),
) -> NodeGraph {
    let mut graph = NodeGraph {
        desc: layout.desc.clone(),
        nodes: std::mem::take(&mut layout.nodes),
    };
    extend(&mut graph, layout);
    layout.desc = graph.desc.clone();
    graph
}

/// `[[composite]]`: each accum or load step's scene rendered to RGBA32F: its texels, in step
/// order (None for the steps that render nothing).
pub fn composite_renders(
    gpu: &Gpu,
    scene: &Scene,
    options: RenderOptions,
) -> Result<Vec<Option<Vec<u8>>>> {
    scene
        .composite
        .iter()
        .map(|step| {
            let Some(sub) = &step.scene else {
                return Ok(None);
            };
            let mut s = (**sub).clone();
            s.output.color = scene::ColorFormat::Rgba32f;
            let assets = crate::assets::load(&s)?;
            let r = Renderer::with_options(gpu, &s, &assets, options.clone())?;
            r.run()?;
            let img = r.read_output()?;
            Ok(Some(bytemuck::cast_slice(&img.pixels).to_vec()))
        })
        .collect()
}

/// Check what the scene asks of the device: sizes, formats, anisotropy (exit 2 when it can't).
fn check_device(gpu: &Gpu, scene: &Scene, assets: &Assets) -> Result<()> {
    let l = gpu.limits();
    let limits = scene::DeviceLimits {
        max_image_dimension_2d: l.max_image_dimension2_d,
        max_sampler_anisotropy: if gpu.features.sampler_anisotropy == vk::TRUE {
            l.max_sampler_anisotropy
        } else {
            1.0
        },
        max_framebuffer_width: l.max_framebuffer_width,
        max_framebuffer_height: l.max_framebuffer_height,
    };
    scene::check_limits(scene, &limits).map_err(|e| InputError(e.to_string()))?;
    check_texture_sizes(scene, assets, l.max_image_dimension2_d)?;
    check_texture_formats(gpu, scene, assets)?;
    let checks = [
        (
            crate::shading::color_format(scene.output.color),
            vk::FormatFeatureFlags::COLOR_ATTACHMENT,
            "output.color",
        ),
        (
            crate::shading::depth_format(scene.output.depth),
            vk::FormatFeatureFlags::DEPTH_STENCIL_ATTACHMENT,
            "output.depth",
        ),
    ];
    if crate::accum::needs_accumulation(scene)
        && !gpu
            .format_features(crate::passes::accumulate::ACCUM_FORMAT)
            .contains(vk::FormatFeatureFlags::COLOR_ATTACHMENT)
    {
        // Even the add passes (no blending) need to render into RGBA32F.
        return Err(InputError(format!(
            "{}: output.samples: the device cannot render into the RGBA32F accumulation image",
            scene.path.display()
        ))
        .into());
    }
    // Translucent draws blend within each sample's own RGBA32F image.
    let blends =
        crate::features::can_blend(gpu.format_features(crate::passes::accumulate::ACCUM_FORMAT));
    if let (true, false, Some(i)) = (
        crate::accum::needs_accumulation(scene),
        blends,
        translucent_object(scene, assets),
    ) {
        return Err(InputError(format!(
            "{}: output.samples: object {i} is translucent, and the device cannot blend into the RGBA32F sample image (use samples = 1)",
            scene.path.display()
        ))
        .into());
    }
    // The image filter's taps blend into an RGBA32F accumulation image (glAccum's ACCUM).
    if scene.filter.is_some() && !blends {
        return Err(InputError(format!(
            "{}: filter: the device cannot blend into the RGBA32F accumulation image the taps add into",
            scene.path.display()
        ))
        .into());
    }
    for (format, need, key) in checks {
        if !gpu.format_features(format).contains(need) {
            return Err(InputError(format!(
                "{}: {key}: the device cannot render to {format:?}",
                scene.path.display()
            ))
            .into());
        }
    }
    Ok(())
}

/// The first object drawn translucent (a translucent scene material or a glTF BLEND one).
fn translucent_object(scene: &Scene, assets: &Assets) -> Option<usize> {
    let own = scene.objects.iter().position(|o| {
        o.material.is_some_and(|m| {
            let m = &scene.materials[m];
            m.is_translucent() && m.logic_op.is_none()
        })
    });
    let file = assets
        .gltf
        .iter()
        .filter(|g| scene.objects[g.object].material.is_none())
        .find(|g| g.material.alpha_mode == scene::AlphaMode::Blend)
        .map(|g| g.object);
    own.or(file)
}

/// An allocation that found the device full, said with the scene file (exit status 2);
/// other errors as they are.
fn out_of_memory(scene: &Scene, e: anyhow::Error) -> anyhow::Error {
    if e.chain().any(|c| c.is::<crate::vk::OutOfDeviceMemory>()) {
        let path = scene.path.display().to_string();
        e.context(format!("{path}: the scene does not fit in device memory"))
    } else {
        e
    }
}

/// Every loaded image against the device's largest 2D image side, the error naming the
/// scene key that brought it in.
fn check_texture_sizes(scene: &Scene, assets: &Assets, max: u32) -> Result<()> {
    for (t, data) in assets.textures.iter().enumerate() {
        let (key, what) = match scene.textures.get(t) {
            Some(st) => (
                format!("textures[{t}].path"),
                format!("texture {}", st.name),
            ),
            None => {
                // A glTF image: the object whose file holds it.
                let o = assets
                    .gltf
                    .iter()
                    .find(|g| g.texture == Some(t) || g.normal == Some(t))
                    .map_or(0, |g| g.object);
                (
                    format!("objects[{o}].gltf"),
                    "an image of the glTF file".into(),
                )
            }
        };
        scene::check_texture_size(scene, &key, &what, (data.width, data.height), max)?;
    }
    if let Some(data) = assets.environment.as_ref().and_then(|e| e.data.as_ref()) {
        let size = (data.width, data.height);
        scene::check_texture_size(scene, "environment", "the environment map", size, max)?;
    }
    Ok(())
}

/// Every scene texture's format (as a KTX file stored it) against what the device samples,
/// the error naming the key and the format: a block-compressed level is uploaded as it is,
/// never decoded, so a device without that format cannot show it.
fn check_texture_formats(gpu: &Gpu, scene: &Scene, assets: &Assets) -> Result<()> {
    let need = vk::FormatFeatureFlags::SAMPLED_IMAGE | vk::FormatFeatureFlags::TRANSFER_DST;
    for (t, data) in assets
        .textures
        .iter()
        .enumerate()
        .take(scene.textures.len())
    {
        if !gpu.format_features(data.format).contains(need) {
            let kind = if data.compressed() {
                "block-compressed, uploaded as stored"
            } else {
                "uncompressed"
            };
            let e = scene.error_at(
                &format!("textures[{t}].path"),
                format!(
                    "the device cannot sample {:?} ({kind}); convert the file to a format it samples",
                    data.format
                ),
            );
            return Err(InputError(e.to_string()).into());
        }
    }
    Ok(())
}

impl Drop for Renderer<'_> {
    /// The passes (which draw the scene's meshes) go before the meshes.
    fn drop(&mut self) {
        drop(self.prepared.take());
        drop(self.gpu_scene.take());
    }
}

/// A frame's kept accumulation image as its graph declares it ([`Renderer::kept_accum`]).
#[derive(Clone, Copy, Debug)]
pub struct KeptAccum {
    pub id: crate::graph::ImageId,
    /// The format the frame declared for it (the accumulation pass's), not a constant.
    pub format: vk::Format,
    pub size: (u32, u32),
    pub usage: vk::ImageUsageFlags,
}

impl KeptAccum {
    /// The image itself, one 2-D level of `format` with `usage`.
    pub fn create(&self, gpu: &Gpu, name: &str) -> Result<crate::vk::GpuImage> {
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(self.format)
            .extent(vk::Extent3D {
                width: self.size.0,
                height: self.size.1,
                depth: 1,
            })
            .mip_levels(1)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(self.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        gpu.create_image(&info, name)
    }
}
