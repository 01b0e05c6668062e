//! Leak checking: counts of the Vulkan objects and memory allocations a [`super::Context`]
//! creates and destroys, in a handle that outlives the context.

use std::sync::Arc;
use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};

use serde::Serialize;

/// The kinds of objects the backend creates (and must destroy).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum ObjectKind {
    /// `VkInstance` (only when the context created it).
    Instance,
    /// `VkDebugUtilsMessengerEXT`.
    DebugMessenger,
    /// `VkDevice` (only when the context created it).
    Device,
    /// The gpu-allocator `Allocator`.
    Allocator,
    /// `VkBuffer`.
    Buffer,
    /// A gpu-allocator allocation (memory bound to a buffer).
    Allocation,
    /// `VkShaderModule`.
    ShaderModule,
    /// `VkDescriptorSetLayout`.
    DescriptorSetLayout,
    /// `VkPipelineLayout`.
    PipelineLayout,
    /// `VkPipeline`.
    Pipeline,
    /// `VkPipelineCache`.
    PipelineCache,
    /// `VkDescriptorPool`.
    DescriptorPool,
    /// `VkCommandPool`.
    CommandPool,
    /// `VkFence`.
    Fence,
    /// `VkQueryPool`.
    QueryPool,
}

impl ObjectKind {
    /// Every kind, in declaration order.
    pub const ALL: [ObjectKind; 15] = [
        ObjectKind::Instance,
        ObjectKind::DebugMessenger,
        ObjectKind::Device,
        ObjectKind::Allocator,
        ObjectKind::Buffer,
        ObjectKind::Allocation,
        ObjectKind::ShaderModule,
        ObjectKind::DescriptorSetLayout,
        ObjectKind::PipelineLayout,
        ObjectKind::Pipeline,
        ObjectKind::PipelineCache,
        ObjectKind::DescriptorPool,
        ObjectKind::CommandPool,
        ObjectKind::Fence,
        ObjectKind::QueryPool,
    ];
}

#[derive(Default)]
struct Counters {
    created: [AtomicI64; 15],
    destroyed: [AtomicI64; 15],
    live_buffer_bytes: AtomicU64,
    peak_buffer_bytes: AtomicU64,
    largest_buffer_bytes: AtomicU64,
    largest_memory_block_bytes: AtomicU64,
    named: AtomicI64,
}

/// Shared counters of created and destroyed objects. Cloning gives another handle to the same
/// counters, so a test can keep one and check it after the context is gone.
#[derive(Clone, Default)]
pub struct LiveObjects(Arc<Counters>);

impl std::fmt::Debug for LiveObjects {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_map()
            .entries(ObjectKind::ALL.iter().map(|&k| (k, self.live(k))))
            .finish()
    }
}

impl LiveObjects {
    /// Objects of a kind created so far.
    pub fn created(&self, kind: ObjectKind) -> i64 {
        self.0.created[kind as usize].load(Ordering::SeqCst)
    }

    /// Objects of a kind created and not yet destroyed.
    pub fn live(&self, kind: ObjectKind) -> i64 {
        self.created(kind) - self.0.destroyed[kind as usize].load(Ordering::SeqCst)
    }

    /// Total objects created so far, all kinds.
    pub fn total_created(&self) -> i64 {
        ObjectKind::ALL.iter().map(|&k| self.created(k)).sum()
    }

    /// The kinds with live objects, and how many: empty once everything was freed.
    pub fn leaked(&self) -> Vec<(ObjectKind, i64)> {
        ObjectKind::ALL
            .iter()
            .map(|&k| (k, self.live(k)))
            .filter(|&(_, n)| n != 0)
            .collect()
    }

    /// Memory statistics of the buffers created so far.
    pub fn memory(&self) -> MemoryStats {
        MemoryStats {
            live_buffer_bytes: self.0.live_buffer_bytes.load(Ordering::SeqCst),
            peak_buffer_bytes: self.0.peak_buffer_bytes.load(Ordering::SeqCst),
            largest_buffer_bytes: self.0.largest_buffer_bytes.load(Ordering::SeqCst),
            largest_memory_block_bytes: self.0.largest_memory_block_bytes.load(Ordering::SeqCst),
        }
    }

    /// Vulkan objects given a debug name (`VK_EXT_debug_utils`) so far.
    pub fn named(&self) -> i64 {
        self.0.named.load(Ordering::SeqCst)
    }

    pub(crate) fn add_named(&self) {
        self.0.named.fetch_add(1, Ordering::SeqCst);
    }

    pub(crate) fn add(&self, kind: ObjectKind) {
        self.0.created[kind as usize].fetch_add(1, Ordering::SeqCst);
    }

    pub(crate) fn sub(&self, kind: ObjectKind) {
        self.0.destroyed[kind as usize].fetch_add(1, Ordering::SeqCst);
    }

    /// Records a new buffer of `bytes` bound to a memory block of `block_bytes`.
    pub(crate) fn add_buffer_bytes(&self, bytes: u64, block_bytes: u64) {
        let c = &self.0;
        let live = c.live_buffer_bytes.fetch_add(bytes, Ordering::SeqCst) + bytes;
        c.peak_buffer_bytes.fetch_max(live, Ordering::SeqCst);
        c.largest_buffer_bytes.fetch_max(bytes, Ordering::SeqCst);
        c.largest_memory_block_bytes
            .fetch_max(block_bytes, Ordering::SeqCst);
    }

    pub(crate) fn sub_buffer_bytes(&self, bytes: u64) {
        self.0.live_buffer_bytes.fetch_sub(bytes, Ordering::SeqCst);
    }
}

/// Buffer memory statistics of a context (all renders so far).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct MemoryStats {
    /// Bytes of buffers alive now.
    pub live_buffer_bytes: u64,
    /// Most buffer bytes alive at once.
    pub peak_buffer_bytes: u64,
    /// The largest single buffer.
    pub largest_buffer_bytes: u64,
    /// The largest `VkDeviceMemory` block a buffer was bound to.
    pub largest_memory_block_bytes: u64,
}
