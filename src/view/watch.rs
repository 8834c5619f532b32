//! Watch mode: the scene file and the files it reads, watched through their directories (an
//! editor that saves by writing a new file and renaming it replaces the inode a file watch
//! would hold), each change waking the window's event loop.

use crate::scene::{Scene, Shape, TextureSource};
use anyhow::{Context as _, Result};
use notify::{RecursiveMode, Watcher};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// The files `scene` is made of: the scene file, its texture, environment and glTF files.
pub fn scene_files(scene: &Scene) -> Vec<PathBuf> {
    let mut files = vec![scene.path.clone()];
    for t in &scene.textures {
        if let TextureSource::Path(p) = &t.source {
            files.push(p.clone());
        }
    }
    // A procedural sky has no file: `files()` is empty for it.
    if let Some(env) = &scene.environment {
        files.extend(env.source.files().into_iter().cloned());
    }
    for o in &scene.objects {
        if let Shape::Gltf(p) = &o.shape {
            files.push(p.clone());
        }
    }
    files.iter().map(|p| absolute(p)).collect()
}

fn absolute(p: &Path) -> PathBuf {
    std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())
}

/// Watches a set of files; `wake` is called (from the watcher's thread) when one changes.
pub struct Watch {
    watcher: notify::RecommendedWatcher,
    files: Arc<Mutex<Vec<PathBuf>>>,
    dirs: Vec<PathBuf>,
}

impl Watch {
    pub fn new(wake: impl Fn() + Send + 'static) -> Result<Watch> {
        let files: Arc<Mutex<Vec<PathBuf>>> = Arc::default();
        let mine = files.clone();
        let watcher = notify::recommended_watcher(move |ev: notify::Result<notify::Event>| {
            let Ok(ev) = ev else { return };
            if ev.kind.is_access() {
                return;
            }
            let files = mine.lock().map(|f| f.clone()).unwrap_or_default();
            if ev
                .paths
                .iter()
                .any(|p| files.iter().any(|f| same_file(f, p)))
            {
                wake();
            }
        })
        .context("starting the file watcher")?;
        Ok(Watch {
            watcher,
            files,
            dirs: Vec::new(),
        })
    }

    /// Watch exactly `files` from now on.
    pub fn set(&mut self, files: Vec<PathBuf>) -> Result<()> {
        let mut dirs: Vec<PathBuf> = files
            .iter()
            .filter_map(|f| f.parent().map(Path::to_path_buf))
            .collect();
        dirs.sort();
        dirs.dedup();
        for d in self.dirs.iter().filter(|d| !dirs.contains(d)) {
            let _ = self.watcher.unwatch(d);
        }
        for d in dirs.iter().filter(|d| !self.dirs.contains(d)) {
            self.watcher
                .watch(d, RecursiveMode::NonRecursive)
                .with_context(|| format!("watching {}", d.display()))?;
        }
        self.dirs = dirs;
        if let Ok(mut f) = self.files.lock() {
            *f = files;
        }
        Ok(())
    }
}

fn same_file(watched: &Path, event: &Path) -> bool {
    watched == event || absolute(event) == watched
}
