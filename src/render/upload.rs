//! [`GrowBuffer`]: a GPU buffer with grow-only capacity that uploads only the byte ranges
//! that changed since the last upload (compared against a CPU shadow copy, in chunks).

use crate::render::error::RenderError;

/// Bytes compared (and written) as one unit.
const CHUNK_BYTES: usize = 64 * 1024;
/// Smallest buffer allocated, bytes.
const MIN_CAPACITY: u64 = 64 * 1024;

/// A vertex (or other) buffer whose capacity only grows and whose uploads skip unchanged
/// chunks.
#[derive(Debug)]
pub(crate) struct GrowBuffer {
    label: &'static str,
    usage: wgpu::BufferUsages,
    buffer: Option<wgpu::Buffer>,
    capacity: u64,
    /// What the GPU buffer holds (its first `shadow.len()` bytes).
    shadow: Vec<u8>,
}

impl GrowBuffer {
    /// An empty buffer; nothing is allocated until the first upload.
    pub fn new(label: &'static str, usage: wgpu::BufferUsages) -> Self {
        Self {
            label,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            buffer: None,
            capacity: 0,
            shadow: Vec::new(),
        }
    }

    /// The GPU buffer, once something was uploaded.
    pub fn buffer(&self) -> Option<&wgpu::Buffer> {
        self.buffer.as_ref()
    }

    /// Bytes of valid data.
    pub fn len_bytes(&self) -> u64 {
        self.shadow.len() as u64
    }

    /// Current capacity in bytes.
    pub fn capacity(&self) -> u64 {
        self.capacity
    }

    /// Makes the buffer hold `bytes`, growing it (to the next power of two) when needed and
    /// otherwise writing only the chunks that differ. Returns the bytes written.
    pub fn upload(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, bytes: &[u8]) -> Result<u64, RenderError> {
        let needed = bytes.len() as u64;
        if needed > self.capacity || self.buffer.is_none() {
            let max = device.limits().max_buffer_size;
            if needed > max {
                return Err(RenderError::BufferTooLarge {
                    what: self.label,
                    bytes: needed,
                    max,
                });
            }
            let capacity = needed.next_power_of_two().max(MIN_CAPACITY).min(max);
            self.buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size: capacity,
                usage: self.usage,
                mapped_at_creation: false,
            }));
            self.capacity = capacity;
            self.shadow.clear();
        }
        let Some(buffer) = &self.buffer else {
            return Ok(0);
        };
        let old_len = self.shadow.len();
        let mut written = 0u64;
        let mut start = 0usize;
        while start < bytes.len() {
            let end = (start + CHUNK_BYTES).min(bytes.len());
            let same = end <= old_len && self.shadow[start..end] == bytes[start..end];
            if same {
                start = end;
                continue;
            }
            // Merge consecutive dirty chunks into one write.
            let mut run_end = end;
            while run_end < bytes.len() {
                let next = (run_end + CHUNK_BYTES).min(bytes.len());
                if next <= old_len && self.shadow[run_end..next] == bytes[run_end..next] {
                    break;
                }
                run_end = next;
            }
            // Buffer writes must be 4-byte aligned: chunks are, and every GPU struct here is
            // a multiple of 4 bytes long.
            debug_assert!(start.is_multiple_of(4) && run_end.is_multiple_of(4));
            queue.write_buffer(buffer, start as u64, &bytes[start..run_end]);
            written += (run_end - start) as u64;
            start = run_end;
        }
        self.shadow.clear();
        self.shadow.extend_from_slice(bytes);
        Ok(written)
    }
}
