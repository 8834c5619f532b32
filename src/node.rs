//! Nodes: a pass declared and built in the same file. A node's `declare` is pure (what the
//! pass reads and writes, for `graph::compile` and for `specula graph` without a GPU); its
//! `build` makes the pass's pipelines and buffers, and runs only for passes the compiled plan
//! keeps. [`NodeGraph`] collects nodes; [`Prepared`] is the one way to run one: compile,
//! hazard check (always in debug builds), build the kept nodes, execute.

use crate::assets::Assets;
use crate::features::Features;
use crate::gpu_scene::GpuScene;
use crate::graph::execute::{Bindings, Executor, FrameStats, Pass};
use crate::graph::{self, Declared, FrameDesc, Plan};
use crate::scene::Scene;
use crate::vk::{Gpu, WaitIdle};
use anyhow::{Context as _, Result};
use std::any::Any;
use std::cell::RefCell;
use std::rc::Rc;
use std::time::Instant;

/// A pass in one piece: `declare` says what it reads and writes and returns the handles of
/// those uses ([`crate::graph::PassBuilder`]); `build` gets the same handles back and makes
/// the pass that records with them.
pub trait Node: 'static {
    /// The handles the declaration returns and the built pass records with.
    type Io: 'static;
    /// The pass as the graph sees it (pure: `specula graph` calls it without a GPU).
    fn declare(&self, frame: &FrameDesc) -> Declared<Self::Io>;
    /// The pass's GPU objects (only for passes the plan keeps).
    fn build(&self, io: &Self::Io, ctx: &BuildCtx) -> Result<Box<dyn Pass>>;
}

/// A node with its declaration's handles, waiting to be built ([`NodeGraph::add`] makes it).
pub trait DeclaredNode {
    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>>;
}

struct WithIo<N: Node> {
    node: N,
    io: N::Io,
}

impl<N: Node> DeclaredNode for WithIo<N> {
    fn build(&self, ctx: &BuildCtx) -> Result<Box<dyn Pass>> {
        self.node.build(&self.io, ctx)
    }
}

/// What a node's `build` may use.
pub struct BuildCtx<'a> {
    pub gpu: &'a Gpu,
    pub desc: &'a FrameDesc,
    /// The prepared scene; None in graphs without one (`specula envmap`, the glAccum harness).
    scene: Option<&'a SceneRes<'a>>,
    shared: &'a Shared,
}

/// A prepared scene, shared by every node that needs it.
pub struct SceneRes<'a> {
    pub scene: &'a Scene,
    pub assets: &'a Assets,
    pub features: &'a Features,
    pub gpu_scene: &'a GpuScene,
}

impl<'a> BuildCtx<'a> {
    /// The prepared scene (a scene node in a graph without a scene is a programming error).
    pub fn scene(&self) -> &'a SceneRes<'a> {
        self.scene.expect("a scene node in a graph without a scene")
    }

    /// The object several passes share (the accumulation samples' shading), built by the
    /// first pass that asks for `key`.
    pub fn shared<T: 'static>(&self, key: &str, make: impl FnOnce() -> Result<T>) -> Result<Rc<T>> {
        self.shared.get_or_make(key, make)
    }
}

/// Objects shared between the passes of one graph, by key.
#[derive(Default)]
pub struct Shared(RefCell<Vec<(String, Rc<dyn Any>)>>);

impl Shared {
    fn get_or_make<T: 'static>(
        &self,
        key: &str,
        make: impl FnOnce() -> Result<T>,
    ) -> Result<Rc<T>> {
        if let Some((_, v)) = self.0.borrow().iter().find(|(k, _)| *k == key) {
            return v
                .clone()
                .downcast::<T>()
                .map_err(|_| anyhow::anyhow!("shared {key}: another type"));
        }
        let v = Rc::new(make()?);
        self.0.borrow_mut().push((key.to_string(), v.clone()));
        Ok(v)
    }
}

/// Nodes in the order they were added, and the frame they declared.
#[derive(Default)]
pub struct NodeGraph {
    pub desc: FrameDesc,
    pub nodes: Vec<Box<dyn DeclaredNode>>,
}

impl NodeGraph {
    pub fn new() -> Self {
        Self::default()
    }

    /// Declare `node`'s pass and keep the node to build it later.
    pub fn add<N: Node>(&mut self, node: N) -> graph::PassId {
        let (pass, io) = node.declare(&self.desc).into_parts();
        let id = self.desc.add_pass(pass);
        self.nodes.push(Box::new(WithIo { node, io }));
        id
    }
}

/// A compiled graph with its kept passes built and its images allocated, ready to run.
/// The first run records every kept pass; later runs record the steady frame, without the
/// passes whose output is kept from the first (`graph::steady_state`).
pub struct Prepared {
    /// The device is idle before the passes and the executor go (by `Drop`).
    _idle: WaitIdle,
    /// The first frame's declaration and plan.
    pub desc: FrameDesc,
    pub plan: Plan,
    /// Every later frame's, where some pass runs once per scene.
    pub steady: Option<(FrameDesc, Plan)>,
    /// Time `graph::compile` took, in microseconds.
    pub compile_us: f64,
    /// `passes[i]` records `desc.passes[i]`; None for culled passes (never built).
    passes: Vec<Option<Box<dyn Pass>>>,
    exec: Option<Executor>,
    /// Whether the first frame has run.
    ran: std::cell::Cell<bool>,
}

/// Compile `desc` (see [`checked`]).
fn compile_checked(desc: &FrameDesc) -> Result<Plan> {
    checked(
        desc,
        graph::compile(desc).context("compiling the frame graph")?,
    )
}

/// `plan`, after debug builds (every test) replay it against its declared accesses.
fn checked(desc: &FrameDesc, plan: Plan) -> Result<Plan> {
    if cfg!(debug_assertions) {
        if let Err(problems) = graph::check_hazards(desc, &plan) {
            anyhow::bail!(
                "the frame graph's plan has hazards:\n{}",
                problems.join("\n")
            );
        }
    }
    Ok(plan)
}

impl Prepared {
    pub fn new(gpu: &Gpu, graph: NodeGraph, scene: Option<&SceneRes>) -> Result<Self> {
        let NodeGraph { desc, nodes } = graph;
        let t0 = Instant::now();
        let plan = graph::compile(&desc).context("compiling the frame graph")?;
        let compile_us = t0.elapsed().as_secs_f64() * 1e6;
        let (desc, plan, steady) = match graph::steady_state(&desc, &plan) {
            Some((first, steady)) => {
                let first_plan = compile_checked(&first)?;
                let steady_plan = compile_checked(&steady)?;
                (first, first_plan, Some((steady, steady_plan)))
            }
            None => {
                let plan = checked(&desc, plan)?;
                (desc, plan, None)
            }
        };
        let mut p = Prepared {
            _idle: gpu.wait_idle_on_drop(),
            desc,
            plan,
            steady,
            compile_us,
            passes: Vec::new(),
            exec: None,
            ran: std::cell::Cell::new(false),
        };
        let shared = Shared::default();
        let mut kept = vec![false; nodes.len()];
        for id in &p.plan.order {
            kept[id.0 as usize] = true;
        }
        let mut failed = None;
        let mut passes = Vec::with_capacity(nodes.len());
        {
            let ctx = BuildCtx {
                gpu,
                desc: &p.desc,
                scene,
                shared: &shared,
            };
            for (node, keep) in nodes.iter().zip(kept) {
                if !keep || failed.is_some() {
                    passes.push(None);
                    continue;
                }
                match node.build(&ctx) {
                    Ok(pass) => passes.push(Some(pass)),
                    Err(e) => {
                        failed = Some(e);
                        passes.push(None);
                    }
                }
            }
        }
        // Only the passes hold shared objects from here on: the last to go frees them.
        drop(shared);
        p.passes = passes;
        // On a failure the passes built so far are dropped with `p`.
        if let Some(e) = failed {
            return Err(e);
        }
        p.exec = Some(Executor::new(gpu, &p.desc, &p.plan)?);
        Ok(p)
    }

    /// Run the plan once.
    pub fn run(&self, gpu: &Gpu) -> Result<FrameStats> {
        self.run_with_progress(gpu, usize::MAX, &mut |_, _| {})
    }

    /// Run the plan once in `chunk`-pass submissions, calling `progress(done, total)` after
    /// each (see [`Executor::run_chunked`]).
    pub fn run_with_progress(
        &self,
        gpu: &Gpu,
        chunk: usize,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<FrameStats> {
        self.run_bound(gpu, &Bindings::default(), chunk, progress)
    }

    /// Run the plan once with `bindings` (its external images and semaphores).
    pub fn run_bound(
        &self,
        gpu: &Gpu,
        bindings: &Bindings,
        chunk: usize,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<FrameStats> {
        let exec = self.exec.as_ref().expect("an executor");
        let (desc, plan) = match &self.steady {
            Some((desc, plan)) if self.ran.get() => (desc, plan),
            _ => (&self.desc, &self.plan),
        };
        let stats = exec.run_bound(gpu, desc, plan, &self.passes, bindings, chunk, progress)?;
        self.ran.set(true);
        Ok(stats)
    }

    /// The plan the next run records: the first frame's, then the steady one.
    pub fn next_plan(&self) -> &Plan {
        match &self.steady {
            Some((_, plan)) if self.ran.get() => plan,
            _ => &self.plan,
        }
    }

    /// The bytes the output pass read back, after a run.
    pub fn readback(&self) -> Option<&[u8]> {
        self.passes.iter().flatten().find_map(|p| p.readback())
    }

    /// The band of output rows that holds row `y`, after a run: (its first row, its bytes),
    /// read through the output pass's staging buffer.
    pub fn read_rows(&self, gpu: &Gpu, y: u32) -> Result<(u32, &[u8])> {
        let exec = self.exec.as_ref().expect("an executor");
        self.passes
            .iter()
            .flatten()
            .find_map(|p| p.read_rows(gpu, exec, &self.desc, y))
            .expect("an output pass")
    }

    /// Image memory the plan allocated, in bytes.
    pub fn image_bytes(&self) -> u64 {
        self.exec.as_ref().map_or(0, |e| e.image_bytes)
    }
}
