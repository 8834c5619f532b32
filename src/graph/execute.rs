//! The executor: allocates the plan's images, records every scheduled pass with its barrier
//! batch, a debug label and a pair of timestamps, submits and waits.
//!
//! This is the only part of the graph that touches Vulkan. Images are allocated once per
//! [`Executor`] and kept for every frame it runs (one frame in flight, so nothing to alias),
//! except external ones (a swapchain image), whose handles each run's [`Bindings`] bring.

use super::{
    check_declared, Access, FrameDesc, ImageBarrier, ImageDesc, ImageId, ImageRef, PassId, Plan,
    Read, Subresource,
};
use crate::vk::{Gpu, GpuImage, Owned, WaitIdle};
use anyhow::{Context as _, Result};
use ash::vk;
use std::cell::RefCell;
use std::time::{Duration, Instant};

/// What a pass records. The executor has already put every image it uses into the
/// declared state; the pass records only its own work. What it owns (pipelines, buffers) is
/// released by `Drop` once the device is idle ([`crate::node::Prepared`] waits for it).
pub trait Pass {
    fn record(&self, ctx: &RecordCtx) -> Result<()>;
    /// What the pass read back into host memory, after a run (the output pass).
    fn readback(&self) -> Option<&[u8]> {
        None
    }
    /// The output pass, after a run: a band of rows holding row `y`, as (its first row, its
    /// bytes), copied into the pass's staging buffer first when it holds another band.
    fn read_rows(
        &self,
        _gpu: &Gpu,
        _exec: &Executor,
        _desc: &FrameDesc,
        _y: u32,
    ) -> Option<Result<(u32, &[u8])>> {
        None
    }
}

/// What a pass may look up while recording. Images are named only through the handles the
/// pass's declaration returned ([`ImageRef`]); in debug builds each is checked against the
/// recording pass's declared uses, so a pass that records an image it did not declare fails
/// with an error naming it.
pub struct RecordCtx<'a> {
    pub gpu: &'a Gpu,
    pub cmd: vk::CommandBuffer,
    pub desc: &'a FrameDesc,
    /// The run's sample window ([`Bindings::window`]).
    pub window: Option<SampleWindow>,
    /// The pass recording.
    pass: PassId,
    exec: &'a Executor,
}

impl RecordCtx<'_> {
    /// Debug builds: `range` of `h` is what the recording pass declared.
    fn check<A>(&self, h: &ImageRef<A>, range: &Subresource) -> Result<()> {
        if cfg!(debug_assertions) {
            check_declared(self.desc.pass(self.pass), h, range).map_err(anyhow::Error::msg)?;
        }
        Ok(())
    }

    /// The image behind `h` (for copies and blits).
    pub fn image<A>(&self, h: &ImageRef<A>) -> Result<vk::Image> {
        self.check(h, &h.range())?;
        Ok(self.exec.image(h.image()))
    }

    /// A view of `range` (within the handle's) of the image (cached for the executor's life).
    pub fn view<A>(
        &self,
        h: &ImageRef<A>,
        range: Subresource,
        ty: vk::ImageViewType,
    ) -> Result<vk::ImageView> {
        self.check(h, &range)?;
        self.exec.view(self.gpu, self.desc, h.image(), range, ty)
    }

    /// A view of what `h` declared, as shaders sample it (a cube view of a cube image's six
    /// layers, an array view of several layers).
    pub fn sampled_view(&self, h: &ImageRef<Read>) -> Result<vk::ImageView> {
        let d = self.desc.image(h.image());
        let range = h.range();
        let ty = if d.cube && range.layer_count == 6 {
            vk::ImageViewType::CUBE
        } else if range.layer_count > 1 {
            vk::ImageViewType::TYPE_2D_ARRAY
        } else {
            vk::ImageViewType::TYPE_2D
        };
        self.view(h, range, ty)
    }

    /// A view of one mip level and layer, as an attachment.
    pub fn attachment_view<A>(
        &self,
        h: &ImageRef<A>,
        mip: u32,
        layer: u32,
    ) -> Result<vk::ImageView> {
        self.view(
            h,
            Subresource::mip_layer(mip, layer),
            vk::ImageViewType::TYPE_2D,
        )
    }

    /// The declaration of the image behind `h` (its size, format, levels).
    pub fn info<A>(&self, h: &ImageRef<A>) -> &ImageDesc {
        self.desc.image(h.image())
    }

    pub fn extent<A>(&self, h: &ImageRef<A>, mip: u32) -> vk::Extent2D {
        let d = self.info(h);
        let (width, height) = super::mip_extent(d.width, d.height, mip);
        vk::Extent2D { width, height }
    }
}

/// GPU time of one pass, from its timestamp pair.
#[derive(Clone, Debug)]
pub struct PassTime {
    pub pass: PassId,
    pub name: String,
    pub kind: &'static str,
    pub gpu_ms: f64,
    /// When the pass started, after the frame's first timestamp.
    pub start_ms: f64,
}

/// What one run of the plan cost.
#[derive(Clone, Debug)]
pub struct FrameStats {
    pub passes: Vec<PassTime>,
    /// CPU time spent recording the command buffer.
    pub record_ms: f64,
    /// Wall time from submit until the fence signalled.
    pub submit_wait_ms: f64,
    /// GPU time from the first timestamp to the last.
    pub gpu_total_ms: f64,
}

type ViewKey = (ImageId, Subresource, vk::ImageViewType);

/// What one run takes from outside the graph: the handle of each external image with the
/// usage it was made with, and the semaphores the submission waits on and signals, both at
/// [`Access::Present`]'s stage (a swapchain's acquire and present semaphores).
#[derive(Clone, Copy, Default)]
pub struct Bindings<'a> {
    pub images: &'a [(ImageId, vk::Image, vk::ImageUsageFlags)],
    /// Waited on by the run's first submission.
    pub wait: Option<vk::Semaphore>,
    /// Signalled by its last.
    pub signal: Option<vk::Semaphore>,
    /// This run's sample window, for a frame whose sample passes it moves (`specula view`'s
    /// refinement frame, `features::SampleSlot`); None for every other frame.
    pub window: Option<SampleWindow>,
}

/// A refinement frame's samples for one run: slot `j` draws sample `j + shift` while that is
/// below `end`, and is skipped past it; the resolve divides by `end`. A per-run argument
/// ([`Bindings::window`], read by passes as [`RecordCtx::window`]), so one prepared frame
/// (its uploads, mips and pipelines made once) serves every refinement step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SampleWindow {
    pub shift: u32,
    pub end: u32,
}

impl SampleWindow {
    /// The sample slot `j` draws this run, or None when it is past the window's end.
    pub fn sample(&self, j: usize) -> Option<usize> {
        let k = j + self.shift as usize;
        (k < self.end as usize).then_some(k)
    }
}

/// The plan's images, views, query pool and command buffer, each released by `Drop` after
/// the device has finished with them.
pub struct Executor {
    /// The device is idle before anything below goes.
    _idle: WaitIdle,
    /// The external images' handles during a run.
    bound: RefCell<Vec<(ImageId, vk::Image)>>,
    views: RefCell<Vec<(ViewKey, Owned<vk::ImageView>)>>,
    images: Vec<Option<GpuImage>>,
    query_pool: Owned<vk::QueryPool>,
    cmd: Owned<vk::CommandBuffer>,
    /// Memory of the images the plan allocates, in bytes (as the driver reports it).
    pub image_bytes: u64,
}

fn to_vk_barrier(
    desc: &FrameDesc,
    exec: &Executor,
    b: &ImageBarrier,
) -> vk::ImageMemoryBarrier2<'static> {
    let d = desc.image(b.image);
    vk::ImageMemoryBarrier2::default()
        .src_stage_mask(b.src_stage)
        .src_access_mask(b.src_access)
        .dst_stage_mask(b.dst_stage)
        .dst_access_mask(b.dst_access)
        .old_layout(b.old_layout)
        .new_layout(b.new_layout)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(exec.image(b.image))
        .subresource_range(b.range.to_vk(d.aspect()))
}

impl Executor {
    /// Allocate every image the plan uses.
    pub fn new(gpu: &Gpu, desc: &FrameDesc, plan: &Plan) -> Result<Executor> {
        let mut images = Vec::with_capacity(desc.images.len());
        let mut image_bytes = 0;
        for (i, d) in desc.images.iter().enumerate() {
            let p = &plan.images[i];
            if !p.allocated || d.external {
                images.push(None);
                continue;
            }
            let flags = if d.cube {
                vk::ImageCreateFlags::CUBE_COMPATIBLE
            } else {
                vk::ImageCreateFlags::empty()
            };
            let info = vk::ImageCreateInfo::default()
                .flags(flags)
                .image_type(vk::ImageType::TYPE_2D)
                .format(d.format)
                .extent(vk::Extent3D {
                    width: d.width,
                    height: d.height,
                    depth: 1,
                })
                .mip_levels(d.mip_levels)
                .array_layers(d.layers)
                .samples(vk::SampleCountFlags::TYPE_1)
                .tiling(vk::ImageTiling::OPTIMAL)
                .usage(p.usage)
                .sharing_mode(vk::SharingMode::EXCLUSIVE)
                .initial_layout(vk::ImageLayout::UNDEFINED);
            // On a failure, what came before is released by drop: a full device is exit 2,
            // not a leak report.
            let img = gpu.create_image(&info, &d.name)?;
            image_bytes += img.bytes;
            images.push(Some(img));
        }
        let query_pool = gpu.own(unsafe {
            gpu.device.create_query_pool(
                &vk::QueryPoolCreateInfo::default()
                    .query_type(vk::QueryType::TIMESTAMP)
                    .query_count((2 * plan.order.len()).max(2) as u32),
                None,
            )
        }?);
        let cmd = gpu.allocate_command_buffer()?;
        Ok(Executor {
            _idle: gpu.wait_idle_on_drop(),
            images,
            bound: RefCell::new(Vec::new()),
            views: RefCell::new(Vec::new()),
            query_pool,
            cmd,
            image_bytes,
        })
    }

    pub fn image_of<A>(&self, h: &ImageRef<A>) -> vk::Image {
        self.image(h.image())
    }

    fn image(&self, id: ImageId) -> vk::Image {
        if let Some(img) = &self.images[id.0 as usize] {
            return img.handle;
        }
        self.bound
            .borrow()
            .iter()
            .find(|b| b.0 == id)
            .expect("the plan allocates every image a scheduled pass uses, or the run binds it")
            .1
    }

    /// Check `b` against the external images `plan` uses and keep their handles for the run.
    /// Views of an external image whose handle changed go (the last run has finished).
    fn bind(&self, desc: &FrameDesc, plan: &Plan, b: &Bindings) -> Result<()> {
        let mut bound = Vec::new();
        for (i, d) in desc.images.iter().enumerate() {
            let id = ImageId(i as u32);
            if !d.external || !plan.images[i].allocated {
                continue;
            }
            let &(_, handle, usage) = b
                .images
                .iter()
                .find(|x| x.0 == id)
                .with_context(|| format!("the external image {} is not bound", d.name))?;
            let need = plan.images[i].usage;
            anyhow::ensure!(
                usage.contains(need),
                "the external image {} was made with usage {usage:?}, the plan needs {need:?}",
                d.name
            );
            bound.push((id, handle));
        }
        let old = self.bound.replace(bound);
        let changed = |id: ImageId| {
            let now = self.bound.borrow().iter().find(|x| x.0 == id).map(|x| x.1);
            old.iter()
                .find(|x| x.0 == id)
                .is_some_and(|x| Some(x.1) != now)
        };
        // The last run has finished: a stale view goes as it is dropped.
        self.views
            .borrow_mut()
            .retain(|((id, _, _), _)| !changed(*id));
        Ok(())
    }

    fn view(
        &self,
        gpu: &Gpu,
        desc: &FrameDesc,
        id: ImageId,
        range: Subresource,
        ty: vk::ImageViewType,
    ) -> Result<vk::ImageView> {
        let key = (id, range, ty);
        if let Some((_, v)) = self.views.borrow().iter().find(|(k, _)| *k == key) {
            return Ok(**v);
        }
        let d = desc.image(id);
        let info = vk::ImageViewCreateInfo::default()
            .image(self.image(id))
            .view_type(ty)
            .format(d.format)
            .subresource_range(range.to_vk(d.aspect()));
        let view = unsafe { gpu.device.create_image_view(&info, None) }
            .with_context(|| format!("creating a view of {}", d.name))?;
        self.views.borrow_mut().push((key, gpu.own(view)));
        Ok(view)
    }

    /// Record pass `i` of the plan's order: start stamp, its barrier batch, the pass in a
    /// debug label, end stamp.
    fn record_pass(
        &self,
        ctx: &RecordCtx,
        plan: &Plan,
        passes: &[Option<Box<dyn Pass>>],
        i: usize,
    ) -> Result<()> {
        let (dev, cmd, desc) = (&ctx.gpu.device, ctx.cmd, ctx.desc);
        let pid = plan.order[i];
        let pass = desc.pass(pid);
        let ctx = &RecordCtx { pass: pid, ..*ctx };
        unsafe {
            dev.cmd_write_timestamp2(
                cmd,
                vk::PipelineStageFlags2::ALL_COMMANDS,
                *self.query_pool,
                2 * i as u32,
            )
        };
        // The barrier batch comes right after the start stamp: on llvmpipe a stamp that no
        // barrier follows is taken before earlier work has finished and under-reports.
        let barriers: Vec<_> = plan.barriers[i]
            .iter()
            .map(|b| to_vk_barrier(desc, self, b))
            .collect();
        let mut dep = vk::DependencyInfo::default().image_memory_barriers(&barriers);
        let exec_only = [vk::MemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
            .dst_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)];
        if barriers.is_empty() {
            // Execution-only: orders the timestamps, makes nothing visible.
            dep = dep.memory_barriers(&exec_only);
        }
        unsafe { dev.cmd_pipeline_barrier2(cmd, &dep) };
        ctx.gpu.begin_label(cmd, &pass.name);
        passes[pid.0 as usize]
            .as_ref()
            .with_context(|| format!("pass {} was scheduled but not built", pass.name))?
            .record(ctx)
            .with_context(|| format!("recording pass {}", pass.name))?;
        ctx.gpu.end_label(cmd);
        unsafe {
            dev.cmd_write_timestamp2(
                cmd,
                vk::PipelineStageFlags2::ALL_COMMANDS,
                *self.query_pool,
                2 * i as u32 + 1,
            )
        };
        Ok(())
    }

    /// Record and run the whole plan once. `passes[i]` records `desc.passes[i]` (culled
    /// passes are None, never built).
    pub fn run(
        &self,
        gpu: &Gpu,
        desc: &FrameDesc,
        plan: &Plan,
        passes: &[Option<Box<dyn Pass>>],
    ) -> Result<FrameStats> {
        self.run_chunked(gpu, desc, plan, passes, usize::MAX, &mut |_, _| {})
    }

    /// [`Executor::run`], submitted `chunk` passes at a time, waiting for each submission and
    /// then calling `progress(passes done, passes in all)`: for a progress bar on long
    /// renders. A barrier orders work across submissions on one queue, so the plan's barriers
    /// hold unchanged; the timestamps then include the gaps between submissions.
    pub fn run_chunked(
        &self,
        gpu: &Gpu,
        desc: &FrameDesc,
        plan: &Plan,
        passes: &[Option<Box<dyn Pass>>],
        chunk: usize,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<FrameStats> {
        let b = Bindings::default();
        self.run_bound(gpu, desc, plan, passes, &b, chunk, progress)
    }

    /// [`Executor::run_chunked`] with `bindings`: its external images and semaphores.
    #[allow(clippy::too_many_arguments)]
    pub fn run_bound(
        &self,
        gpu: &Gpu,
        desc: &FrameDesc,
        plan: &Plan,
        passes: &[Option<Box<dyn Pass>>],
        bindings: &Bindings,
        chunk: usize,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<FrameStats> {
        assert_eq!(
            passes.len(),
            desc.passes.len(),
            "one recorder per declared pass"
        );
        self.bind(desc, plan, bindings)?;
        let stage = Access::Present.info().stage;
        let semaphore = |s: vk::Semaphore| {
            vk::SemaphoreSubmitInfo::default()
                .semaphore(s)
                .stage_mask(stage)
        };
        let waits: Vec<_> = bindings.wait.into_iter().map(semaphore).collect();
        let signals: Vec<_> = bindings.signal.into_iter().map(semaphore).collect();
        let dev = &gpu.device;
        let cmd = *self.cmd;
        let ctx = RecordCtx {
            gpu,
            cmd,
            desc,
            window: bindings.window,
            pass: PassId(0),
            exec: self,
        };
        let total = plan.order.len();
        let chunk = chunk.max(1);
        let (mut record_ms, mut submit_wait_ms) = (0.0, 0.0);
        let mut start = 0usize;
        loop {
            let end = total.min(start.saturating_add(chunk));
            let t0 = Instant::now();
            unsafe {
                dev.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())?;
                dev.begin_command_buffer(
                    cmd,
                    &vk::CommandBufferBeginInfo::default()
                        .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )?;
                if start == 0 {
                    dev.cmd_reset_query_pool(cmd, *self.query_pool, 0, (2 * total).max(2) as u32);
                }
            }
            for i in start..end {
                self.record_pass(&ctx, plan, passes, i)?;
            }
            if end == total && !plan.final_barriers.is_empty() {
                let barriers: Vec<_> = plan
                    .final_barriers
                    .iter()
                    .map(|b| to_vk_barrier(desc, self, b))
                    .collect();
                unsafe {
                    dev.cmd_pipeline_barrier2(
                        cmd,
                        &vk::DependencyInfo::default().image_memory_barriers(&barriers),
                    )
                };
            }
            unsafe { dev.end_command_buffer(cmd)? };
            record_ms += t0.elapsed().as_secs_f64() * 1e3;
            let t1 = Instant::now();
            let (wait, signal) = (
                if start == 0 { &waits[..] } else { &[] },
                if end == total { &signals[..] } else { &[] },
            );
            gpu.submit_and_wait_with(cmd, wait, signal, Duration::from_secs(300))?;
            submit_wait_ms += t1.elapsed().as_secs_f64() * 1e3;
            progress(end, total);
            if end == total {
                break;
            }
            start = end;
        }

        let n = 2 * plan.order.len();
        let mut stamps = vec![0u64; n];
        if n > 0 {
            unsafe {
                dev.get_query_pool_results(
                    *self.query_pool,
                    0,
                    &mut stamps,
                    vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
                )
            }?;
        }
        let tick_ms = gpu.timestamp_period() * 1e-6;
        let passes = plan
            .order
            .iter()
            .enumerate()
            .map(|(i, &pid)| PassTime {
                pass: pid,
                name: desc.pass(pid).name.clone(),
                kind: desc.pass(pid).kind.as_str(),
                gpu_ms: stamps[2 * i + 1].saturating_sub(stamps[2 * i]) as f64 * tick_ms,
                start_ms: stamps[2 * i].saturating_sub(stamps[0]) as f64 * tick_ms,
            })
            .collect();
        let gpu_total_ms = if n > 0 {
            stamps[n - 1].saturating_sub(stamps[0]) as f64 * tick_ms
        } else {
            0.0
        };
        Ok(FrameStats {
            passes,
            record_ms,
            submit_wait_ms,
            gpu_total_ms,
        })
    }
}
