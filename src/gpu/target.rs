//! [`TargetBuffer`]: a range of a buffer of the caller's that renders write pixel records
//! into, made by [`crate::gpu::Context::target_buffer`] (on its own, so the context, the dispatch and
//! the external-device module all use it without importing each other).

use ash::vk;

/// A range of a buffer of the caller's that renders write pixel records into
/// ([`crate::render::VulkanRenderer::render_to_buffer`]; made by the `unsafe`
/// [`crate::gpu::Context::target_buffer`], whose contract covers its use): record `y * width + x` at byte
/// `offset + (y * width + x) * R`, `R` the bytes of the kernel's record
/// ([`crate::gpu::Kernel::record_layout`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TargetBuffer {
    pub(super) buffer: vk::Buffer,
    pub(super) offset: u64,
    pub(super) size: u64,
    /// The device it belongs to (renders on another context's device are refused).
    pub(super) device: vk::Device,
}

impl TargetBuffer {
    /// The buffer.
    pub fn buffer(&self) -> vk::Buffer {
        self.buffer
    }

    /// Where the first record goes, in bytes from the start of the buffer.
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// The bytes renders may write, from [`TargetBuffer::offset`].
    pub fn size(&self) -> u64 {
        self.size
    }
}
