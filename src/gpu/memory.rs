//! Buffers with memory from gpu-allocator.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};

use super::device::DeviceShared;
use super::error::{Result, TileSite};
use super::tracking::ObjectKind;

/// A host-visible storage buffer the GPU writes and the host reads back
/// (`MemoryLocation::GpuToCpu`, a dedicated allocation of exactly its size, so the device
/// memory a render holds is what its plan says; kept between renders by the context's
/// [`super::pool::BufferPool`]). Destroyed and freed on drop.
pub(crate) struct ReadbackBuffer {
    raw: vk::Buffer,
    allocation: Option<Allocation>,
    size: u64,
    device: Arc<DeviceShared>,
}

/// Where errors of a buffer's creation are reported: at the tile it is made for (read-back
/// buffers) or plainly (a kernel's scene data, made with its pipeline).
#[derive(Clone, Copy)]
enum Site {
    Tile(TileSite, std::time::Duration),
    Kernel,
}

impl Site {
    fn vk(self, call: &'static str, result: vk::Result) -> super::GpuError {
        match self {
            Site::Tile(site, timeout) => site.vk(call, result, timeout),
            Site::Kernel => super::GpuError::Vk { call, result },
        }
    }

    fn alloc(self, name: &str, source: gpu_allocator::AllocationError) -> super::GpuError {
        match self {
            Site::Tile(site, _) => site.alloc(name, source),
            Site::Kernel => super::GpuError::Allocation {
                what: name.to_string(),
                source,
            },
        }
    }
}

impl ReadbackBuffer {
    /// A storage buffer of `size` bytes with a dedicated allocation at `location`, not bound
    /// yet; returns it with the memory and offset to bind.
    fn create(
        device: &Arc<DeviceShared>,
        size: u64,
        name: &str,
        location: MemoryLocation,
        site: Site,
    ) -> Result<(ReadbackBuffer, vk::DeviceMemory, u64)> {
        let info = vk::BufferCreateInfo::default()
            .size(size)
            .usage(vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: valid create info (non-zero size, exclusive sharing) on a live device.
        let raw = unsafe { device.raw.create_buffer(&info, None) }
            .map_err(|r| site.vk("vkCreateBuffer", r))?;
        device.live.add(ObjectKind::Buffer);
        device.name_object(raw, &format!("sdfmarch buffer '{name}'"));
        // From here on `buffer` owns `raw`: an early return destroys it.
        let mut buffer = ReadbackBuffer {
            raw,
            allocation: None,
            size,
            device: device.clone(),
        };
        // SAFETY: `raw` is a live buffer of this device.
        let requirements = unsafe { device.raw.get_buffer_memory_requirements(raw) };
        let allocation = device
            .allocator()
            .allocate(&AllocationCreateDesc {
                name,
                requirements,
                location,
                linear: true,
                allocation_scheme: AllocationScheme::DedicatedBuffer(raw),
            })
            .map_err(|e| site.alloc(name, e))?;
        device.live.add(ObjectKind::Allocation);
        let (memory, offset, block) = (
            // SAFETY: the memory is only bound to this buffer, and the allocation is freed
            // (in `Drop`) only after the buffer is destroyed.
            unsafe { allocation.memory() },
            allocation.offset(),
            allocation.size(),
        );
        buffer.allocation = Some(allocation);
        device.live.add_buffer_bytes(size, block);
        Ok((buffer, memory, offset))
    }

    /// Binds the buffer to the memory [`Self::create`] returned.
    fn bind(&self, memory: vk::DeviceMemory, offset: u64, site: Site) -> Result<()> {
        // SAFETY: the allocation satisfies the buffer's requirements (gpu-allocator), the buffer
        // is not bound yet.
        unsafe { self.device.raw.bind_buffer_memory(self.raw, memory, offset) }
            .map_err(|r| site.vk("vkBindBufferMemory", r))
    }

    /// Creates a buffer of `size` bytes. Errors name `site` (the tile it is made for).
    pub fn new(
        device: &Arc<DeviceShared>,
        size: u64,
        name: &str,
        site: TileSite,
        timeout: std::time::Duration,
    ) -> Result<ReadbackBuffer> {
        let site = Site::Tile(site, timeout);
        let (buffer, memory, offset) =
            Self::create(device, size, name, MemoryLocation::GpuToCpu, site)?;
        buffer.bind(memory, offset, site)?;
        if buffer.mapped().is_none() {
            return Err(site.alloc(
                name,
                gpu_allocator::AllocationError::FailedToMap("GpuToCpu memory is not mapped".into()),
            ));
        }
        Ok(buffer)
    }

    /// Its size in bytes.
    pub fn size(&self) -> u64 {
        self.size
    }

    /// The raw buffer.
    pub fn raw(&self) -> vk::Buffer {
        self.raw
    }

    /// The mapped contents. Read only after the fence of the work writing it was waited for,
    /// after [`Self::invalidate`].
    pub fn mapped(&self) -> Option<&[u8]> {
        self.allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .map(|s| &s[..self.size as usize])
    }

    /// Makes device writes visible to the host on memory that is not host-coherent (a no-op
    /// on coherent memory, which gpu-allocator picks for `GpuToCpu` whenever it exists).
    pub fn invalidate(&self) -> Result<()> {
        let Some(a) = &self.allocation else {
            return Ok(());
        };
        if a.memory_properties()
            .contains(vk::MemoryPropertyFlags::HOST_COHERENT)
        {
            return Ok(());
        }
        // SAFETY: the memory handle is only used for this range call.
        let memory = unsafe { a.memory() };
        // The allocation is dedicated: it is the whole memory object.
        let range = vk::MappedMemoryRange::default()
            .memory(memory)
            .offset(0)
            .size(vk::WHOLE_SIZE);
        // SAFETY: the memory is mapped (gpu-allocator maps host-visible blocks persistently).
        unsafe { self.device.raw.invalidate_mapped_memory_ranges(&[range]) }.map_err(|result| {
            super::GpuError::Vk {
                call: "vkInvalidateMappedMemoryRanges",
                result,
            }
        })
    }
}

impl ReadbackBuffer {
    /// A host-written, device-read storage buffer holding `bytes` (`MemoryLocation::CpuToGpu`,
    /// dedicated): the scene data of a kernel ([`crate::abi::SCENE_DATA_FIRST_BINDING`]).
    pub fn upload(device: &Arc<DeviceShared>, bytes: &[u8], name: &str) -> Result<ReadbackBuffer> {
        let site = Site::Kernel;
        let size = bytes.len().max(16) as u64;
        let (mut buffer, memory, offset) =
            Self::create(device, size, name, MemoryLocation::CpuToGpu, site)?;
        let allocation = buffer
            .allocation
            .as_mut()
            .expect("created with its allocation");
        let coherent = allocation
            .memory_properties()
            .contains(vk::MemoryPropertyFlags::HOST_COHERENT);
        let Some(mapped) = allocation.mapped_slice_mut() else {
            return Err(site.alloc(
                name,
                gpu_allocator::AllocationError::FailedToMap("CpuToGpu memory is not mapped".into()),
            ));
        };
        mapped[..bytes.len()].copy_from_slice(bytes);
        if !coherent {
            let range = vk::MappedMemoryRange::default()
                .memory(memory)
                .offset(0)
                .size(vk::WHOLE_SIZE);
            // SAFETY: the memory is mapped (gpu-allocator maps host-visible blocks persistently)
            // and the allocation is dedicated, so the range is the whole memory object.
            unsafe { device.raw.flush_mapped_memory_ranges(&[range]) }
                .map_err(|r| site.vk("vkFlushMappedMemoryRanges", r))?;
        }
        buffer.bind(memory, offset, site)?;
        Ok(buffer)
    }
}

impl Drop for ReadbackBuffer {
    fn drop(&mut self) {
        // SAFETY: the buffer was created from this device and no pending GPU work uses it (the
        // dispatcher waits for every batch fence before dropping its buffers).
        unsafe { self.device.raw.destroy_buffer(self.raw, None) };
        self.device.live.sub(ObjectKind::Buffer);
        if let Some(allocation) = self.allocation.take() {
            // Freeing only fails on an internal allocator inconsistency; nothing to do then.
            let _ = self.device.allocator().free(allocation);
            self.device.live.sub(ObjectKind::Allocation);
            self.device.live.sub_buffer_bytes(self.size);
        }
    }
}
