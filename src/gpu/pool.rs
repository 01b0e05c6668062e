//! The read-back buffers a [`super::Context`] keeps between renders: a render takes one per
//! ring slot and gives them back when it ends well, so repeated renders allocate no device
//! memory (on a CPU device such as lavapipe, fresh device memory is fresh host pages: a page
//! fault for every 4 KiB the kernel writes).

use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::device::DeviceShared;
use super::error::{Result, TileSite};
use super::memory::ReadbackBuffer;

/// At most this many buffers are kept (two renders of the default ring at once); more given
/// back are freed, the smallest first.
pub(crate) const MAX_POOLED: usize = 4;

/// Free read-back buffers of one device, any size. Dropping it frees them (each buffer holds
/// its device alive until then).
#[derive(Default)]
pub(crate) struct BufferPool {
    free: Mutex<Vec<ReadbackBuffer>>,
}

impl BufferPool {
    /// A free buffer of at least `size` bytes, the smallest that fits; when none fits, the free
    /// buffers that are too small are freed (a larger tile or batch came: the pool grows to
    /// it) and a buffer of exactly `size` bytes is created, named `name`, its errors naming
    /// `site`.
    pub fn take(
        &self,
        device: &Arc<DeviceShared>,
        size: u64,
        name: &str,
        site: TileSite,
        timeout: Duration,
    ) -> Result<ReadbackBuffer> {
        let too_small = {
            let mut free = self.lock();
            let best = (0..free.len())
                .filter(|&i| free[i].size() >= size)
                .min_by_key(|&i| free[i].size());
            if let Some(i) = best {
                return Ok(free.swap_remove(i));
            }
            std::mem::take(&mut *free)
        };
        // Freed outside the lock: freeing takes the allocator's lock.
        drop(too_small);
        ReadbackBuffer::new(device, size, name, site, timeout)
    }

    /// Keeps `buffers` for later renders: their work is finished (the fences of every batch
    /// that wrote them were waited for). Beyond [`MAX_POOLED`] the smallest are freed.
    pub fn give_back(&self, buffers: impl IntoIterator<Item = ReadbackBuffer>) {
        let extra = {
            let mut free = self.lock();
            free.extend(buffers);
            free.sort_by_key(|b| std::cmp::Reverse(b.size()));
            let keep = free.len().min(MAX_POOLED);
            free.split_off(keep)
        };
        drop(extra);
    }

    /// Frees every free buffer; returns their bytes.
    pub fn clear(&self) -> u64 {
        let free = std::mem::take(&mut *self.lock());
        free.iter().map(ReadbackBuffer::size).sum()
    }

    /// The free buffers and their bytes.
    pub fn held(&self) -> (usize, u64) {
        let free = self.lock();
        (free.len(), free.iter().map(ReadbackBuffer::size).sum())
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<ReadbackBuffer>> {
        // A panic while the lock was held left the list as it was: still a valid list.
        self.free.lock().unwrap_or_else(|e| e.into_inner())
    }
}
