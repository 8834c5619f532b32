//! The access-type table, in the spirit of vk-sync: every way a pass may touch an
//! image maps to one exact synchronization2 stage, access mask, layout and usage.

use ash::vk;

/// How a pass uses an image subresource.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Access {
    /// Source of `vkCmdBlitImage2`.
    BlitSrc,
    /// Destination of `vkCmdBlitImage2`.
    BlitDst,
    /// Source of an image copy (image to buffer for readback, image to image).
    CopySrc,
    /// Destination of a copy (buffer to image for uploads).
    CopyDst,
    /// Destination of `vkCmdClearColorImage` / `vkCmdClearDepthStencilImage`.
    ClearDst,
    /// Colour attachment, written only.
    ColorAttachmentWrite,
    /// Colour attachment, read and written (blending, logic ops).
    ColorAttachmentBlend,
    /// Depth attachment with depth test and depth writes.
    DepthAttachmentWrite,
    /// Depth attachment with depth test only.
    DepthAttachmentRead,
    /// Sampled in a fragment shader.
    FragmentSampled,
    /// Sampled in a compute shader.
    ComputeSampled,
    /// Storage image read in a compute shader.
    ComputeStorageRead,
    /// Storage image written in a compute shader.
    ComputeStorageWrite,
    /// Storage image read and written in a compute shader.
    ComputeStorageReadWrite,
    /// Read by the presentation engine (`vkQueuePresentKHR`): a swapchain image's final
    /// state, and, as an import's `initial`, its state once acquired (contents undefined).
    /// The engine is outside the pipeline: the executor waits on the acquire semaphore and
    /// signals the present semaphore at this access's stage, which chains the two to the
    /// image's first and last barriers.
    Present,
}

/// What one [`Access`] means to Vulkan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AccessInfo {
    pub stage: vk::PipelineStageFlags2,
    pub access: vk::AccessFlags2,
    pub layout: vk::ImageLayout,
    /// The access writes the image (it may also read it, see [`AccessInfo::reads`]).
    pub write: bool,
    pub usage: vk::ImageUsageFlags,
}

/// Every access flag that writes memory; the rest read.
pub const WRITE_ACCESS: vk::AccessFlags2 = vk::AccessFlags2::from_raw(
    vk::AccessFlags2::SHADER_WRITE.as_raw()
        | vk::AccessFlags2::COLOR_ATTACHMENT_WRITE.as_raw()
        | vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE.as_raw()
        | vk::AccessFlags2::TRANSFER_WRITE.as_raw()
        | vk::AccessFlags2::HOST_WRITE.as_raw()
        | vk::AccessFlags2::MEMORY_WRITE.as_raw()
        | vk::AccessFlags2::SHADER_STORAGE_WRITE.as_raw(),
);

impl AccessInfo {
    /// The access reads the old contents (pure reads, blending, depth test, storage read-write).
    pub fn reads(&self) -> bool {
        !(self.access & !WRITE_ACCESS).is_empty()
    }
}

impl Access {
    pub const ALL: [Access; 15] = [
        Access::BlitSrc,
        Access::BlitDst,
        Access::CopySrc,
        Access::CopyDst,
        Access::ClearDst,
        Access::ColorAttachmentWrite,
        Access::ColorAttachmentBlend,
        Access::DepthAttachmentWrite,
        Access::DepthAttachmentRead,
        Access::FragmentSampled,
        Access::ComputeSampled,
        Access::ComputeStorageRead,
        Access::ComputeStorageWrite,
        Access::ComputeStorageReadWrite,
        Access::Present,
    ];

    pub fn info(self) -> AccessInfo {
        use vk::AccessFlags2 as A;
        use vk::ImageLayout as L;
        use vk::ImageUsageFlags as U;
        use vk::PipelineStageFlags2 as S;
        // Depth tests may run early or late depending on the shader, so both stages.
        let depth = S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS;
        let (stage, access, layout, write, usage) = match self {
            Access::BlitSrc => (
                S::BLIT,
                A::TRANSFER_READ,
                L::TRANSFER_SRC_OPTIMAL,
                false,
                U::TRANSFER_SRC,
            ),
            Access::BlitDst => (
                S::BLIT,
                A::TRANSFER_WRITE,
                L::TRANSFER_DST_OPTIMAL,
                true,
                U::TRANSFER_DST,
            ),
            Access::CopySrc => (
                S::COPY,
                A::TRANSFER_READ,
                L::TRANSFER_SRC_OPTIMAL,
                false,
                U::TRANSFER_SRC,
            ),
            Access::CopyDst => (
                S::COPY,
                A::TRANSFER_WRITE,
                L::TRANSFER_DST_OPTIMAL,
                true,
                U::TRANSFER_DST,
            ),
            Access::ClearDst => (
                S::CLEAR,
                A::TRANSFER_WRITE,
                L::TRANSFER_DST_OPTIMAL,
                true,
                U::TRANSFER_DST,
            ),
            Access::ColorAttachmentWrite => (
                S::COLOR_ATTACHMENT_OUTPUT,
                A::COLOR_ATTACHMENT_WRITE,
                L::COLOR_ATTACHMENT_OPTIMAL,
                true,
                U::COLOR_ATTACHMENT,
            ),
            Access::ColorAttachmentBlend => (
                S::COLOR_ATTACHMENT_OUTPUT,
                A::COLOR_ATTACHMENT_READ | A::COLOR_ATTACHMENT_WRITE,
                L::COLOR_ATTACHMENT_OPTIMAL,
                true,
                U::COLOR_ATTACHMENT,
            ),
            Access::DepthAttachmentWrite => (
                depth,
                A::DEPTH_STENCIL_ATTACHMENT_READ | A::DEPTH_STENCIL_ATTACHMENT_WRITE,
                L::DEPTH_ATTACHMENT_OPTIMAL,
                true,
                U::DEPTH_STENCIL_ATTACHMENT,
            ),
            Access::DepthAttachmentRead => (
                depth,
                A::DEPTH_STENCIL_ATTACHMENT_READ,
                L::DEPTH_READ_ONLY_OPTIMAL,
                false,
                U::DEPTH_STENCIL_ATTACHMENT,
            ),
            Access::FragmentSampled => (
                S::FRAGMENT_SHADER,
                A::SHADER_SAMPLED_READ,
                L::SHADER_READ_ONLY_OPTIMAL,
                false,
                U::SAMPLED,
            ),
            Access::ComputeSampled => (
                S::COMPUTE_SHADER,
                A::SHADER_SAMPLED_READ,
                L::SHADER_READ_ONLY_OPTIMAL,
                false,
                U::SAMPLED,
            ),
            Access::ComputeStorageRead => (
                S::COMPUTE_SHADER,
                A::SHADER_STORAGE_READ,
                L::GENERAL,
                false,
                U::STORAGE,
            ),
            Access::ComputeStorageWrite => (
                S::COMPUTE_SHADER,
                A::SHADER_STORAGE_WRITE,
                L::GENERAL,
                true,
                U::STORAGE,
            ),
            Access::ComputeStorageReadWrite => (
                S::COMPUTE_SHADER,
                A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE,
                L::GENERAL,
                true,
                U::STORAGE,
            ),
            // No access of its own: the semaphores make the memory available and visible.
            Access::Present => (
                S::ALL_COMMANDS,
                A::NONE,
                L::PRESENT_SRC_KHR,
                false,
                U::empty(),
            ),
        };
        AccessInfo {
            stage,
            access,
            layout,
            write,
            usage,
        }
    }

    /// What a use with this access does, the attachment load included: a colour attachment
    /// written without `discard` keeps its old contents (LOAD_OP_LOAD), and the load reads
    /// them. Depth attachment accesses read already (the depth test).
    pub fn use_info(self, discard: bool) -> AccessInfo {
        let mut info = self.info();
        if self == Access::ColorAttachmentWrite && !discard {
            info.access |= vk::AccessFlags2::COLOR_ATTACHMENT_READ;
        }
        info
    }

    /// Depth accesses need a depth format; the others need a colour format.
    pub fn is_depth(self) -> bool {
        matches!(
            self,
            Access::DepthAttachmentWrite | Access::DepthAttachmentRead
        )
    }

    /// Accesses that are only valid on colour images (transfers and sampling work on both).
    pub fn is_color_only(self) -> bool {
        matches!(
            self,
            Access::ColorAttachmentWrite
                | Access::ColorAttachmentBlend
                | Access::ComputeStorageRead
                | Access::ComputeStorageWrite
                | Access::ComputeStorageReadWrite
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vk::AccessFlags2 as A;
    use vk::ImageLayout as L;
    use vk::ImageUsageFlags as U;
    use vk::PipelineStageFlags2 as S;

    #[test]
    fn every_table_entry() {
        let depth = S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS;
        let expected = [
            (
                Access::BlitSrc,
                S::BLIT,
                A::TRANSFER_READ,
                L::TRANSFER_SRC_OPTIMAL,
                false,
                U::TRANSFER_SRC,
            ),
            (
                Access::BlitDst,
                S::BLIT,
                A::TRANSFER_WRITE,
                L::TRANSFER_DST_OPTIMAL,
                true,
                U::TRANSFER_DST,
            ),
            (
                Access::CopySrc,
                S::COPY,
                A::TRANSFER_READ,
                L::TRANSFER_SRC_OPTIMAL,
                false,
                U::TRANSFER_SRC,
            ),
            (
                Access::CopyDst,
                S::COPY,
                A::TRANSFER_WRITE,
                L::TRANSFER_DST_OPTIMAL,
                true,
                U::TRANSFER_DST,
            ),
            (
                Access::ClearDst,
                S::CLEAR,
                A::TRANSFER_WRITE,
                L::TRANSFER_DST_OPTIMAL,
                true,
                U::TRANSFER_DST,
            ),
            (
                Access::ColorAttachmentWrite,
                S::COLOR_ATTACHMENT_OUTPUT,
                A::COLOR_ATTACHMENT_WRITE,
                L::COLOR_ATTACHMENT_OPTIMAL,
                true,
                U::COLOR_ATTACHMENT,
            ),
            (
                Access::ColorAttachmentBlend,
                S::COLOR_ATTACHMENT_OUTPUT,
                A::COLOR_ATTACHMENT_READ | A::COLOR_ATTACHMENT_WRITE,
                L::COLOR_ATTACHMENT_OPTIMAL,
                true,
                U::COLOR_ATTACHMENT,
            ),
            (
                Access::DepthAttachmentWrite,
                depth,
                A::DEPTH_STENCIL_ATTACHMENT_READ | A::DEPTH_STENCIL_ATTACHMENT_WRITE,
                L::DEPTH_ATTACHMENT_OPTIMAL,
                true,
                U::DEPTH_STENCIL_ATTACHMENT,
            ),
            (
                Access::DepthAttachmentRead,
                depth,
                A::DEPTH_STENCIL_ATTACHMENT_READ,
                L::DEPTH_READ_ONLY_OPTIMAL,
                false,
                U::DEPTH_STENCIL_ATTACHMENT,
            ),
            (
                Access::FragmentSampled,
                S::FRAGMENT_SHADER,
                A::SHADER_SAMPLED_READ,
                L::SHADER_READ_ONLY_OPTIMAL,
                false,
                U::SAMPLED,
            ),
            (
                Access::ComputeSampled,
                S::COMPUTE_SHADER,
                A::SHADER_SAMPLED_READ,
                L::SHADER_READ_ONLY_OPTIMAL,
                false,
                U::SAMPLED,
            ),
            (
                Access::ComputeStorageRead,
                S::COMPUTE_SHADER,
                A::SHADER_STORAGE_READ,
                L::GENERAL,
                false,
                U::STORAGE,
            ),
            (
                Access::ComputeStorageWrite,
                S::COMPUTE_SHADER,
                A::SHADER_STORAGE_WRITE,
                L::GENERAL,
                true,
                U::STORAGE,
            ),
            (
                Access::ComputeStorageReadWrite,
                S::COMPUTE_SHADER,
                A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE,
                L::GENERAL,
                true,
                U::STORAGE,
            ),
            (
                Access::Present,
                S::ALL_COMMANDS,
                A::NONE,
                L::PRESENT_SRC_KHR,
                false,
                U::empty(),
            ),
        ];
        assert_eq!(expected.len(), Access::ALL.len());
        for (i, (access, stage, flags, layout, write, usage)) in expected.into_iter().enumerate() {
            // ALL lists the entries in this order, so nothing is missing or doubled.
            assert_eq!(Access::ALL[i], access);
            let info = access.info();
            assert_eq!(info.stage, stage, "{access:?} stage");
            assert_eq!(info.access, flags, "{access:?} access");
            assert_eq!(info.layout, layout, "{access:?} layout");
            assert_eq!(info.write, write, "{access:?} write");
            assert_eq!(info.usage, usage, "{access:?} usage");
            // A write access has a write bit and a read access has none.
            assert_eq!(
                !(info.access & WRITE_ACCESS).is_empty(),
                write,
                "{access:?} write bits"
            );
        }
    }

    #[test]
    fn a_kept_colour_attachment_is_loaded() {
        let kept = Access::ColorAttachmentWrite.use_info(false);
        assert_eq!(
            kept.access,
            A::COLOR_ATTACHMENT_READ | A::COLOR_ATTACHMENT_WRITE
        );
        assert!(kept.reads());
        assert_eq!(
            Access::ColorAttachmentWrite.use_info(true),
            Access::ColorAttachmentWrite.info()
        );
        for a in Access::ALL
            .into_iter()
            .filter(|a| *a != Access::ColorAttachmentWrite)
        {
            assert_eq!(a.use_info(false), a.info(), "{a:?}");
            assert_eq!(a.use_info(true), a.info(), "{a:?}");
        }
    }

    #[test]
    fn reads_old_contents() {
        let reading: Vec<Access> = Access::ALL
            .into_iter()
            .filter(|a| a.info().reads())
            .collect();
        assert_eq!(
            reading,
            [
                Access::BlitSrc,
                Access::CopySrc,
                Access::ColorAttachmentBlend,
                Access::DepthAttachmentWrite,
                Access::DepthAttachmentRead,
                Access::FragmentSampled,
                Access::ComputeSampled,
                Access::ComputeStorageRead,
                Access::ComputeStorageReadWrite,
            ]
        );
    }
}
