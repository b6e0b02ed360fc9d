//! Output memory recycled between `Section.stiffness` calls. A large batch's results are hundreds of
//! bytes per state in fresh memory, and the first touch of fresh pages (the kernel's page faults and
//! zeroing) costs about as much as evaluating the law; the system allocator hands arrays of tens of MB
//! back to the kernel when they are freed, so a loop of calls would pay it every time. Here an output
//! array's buffer returns to a small pool when numpy frees the array, and the next call asking for the same
//! length takes it back with its pages already mapped.
use numpy::ndarray::{ArrayViewD, IxDyn};
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use std::sync::Mutex;

/// Most bytes the pool keeps (about two sets of all three outputs of 10^5 states).
pub const POOL_BYTES: usize = 128 << 20;
/// Most buffers the pool keeps.
const POOL_BUFFERS: usize = 12;

static POOL: Mutex<Vec<Vec<f64>>> = Mutex::new(Vec::new());

fn lock() -> std::sync::MutexGuard<'static, Vec<Vec<f64>>> {
    // A panic while holding the lock leaves only a list of buffers behind: still valid.
    POOL.lock().unwrap_or_else(|e| e.into_inner())
}

/// A buffer of exactly `len` values: one from the pool (holding old values) or a new zeroed one.
fn take(len: usize) -> Vec<f64> {
    let mut pool = lock();
    match pool.iter().position(|b| b.len() == len) {
        Some(i) => pool.swap_remove(i),
        None => vec![0.0; len],
    }
}

/// Keep `buf` for a later call when it fits in the pool's bounds, else free it.
fn give_back(buf: Vec<f64>) {
    let bytes = |b: &Vec<f64>| b.len() * std::mem::size_of::<f64>();
    let mut pool = lock();
    let held: usize = pool.iter().map(bytes).sum();
    if !buf.is_empty() && pool.len() < POOL_BUFFERS && held + bytes(&buf) <= POOL_BYTES {
        pool.push(buf);
    }
}

/// The owner of an output array's memory (the array's `base`): gives the buffer back to the pool when
/// numpy frees the array.
#[pyclass(frozen, module = "vamflex._native")]
pub struct OutputBuffer {
    buf: Vec<f64>,
}

impl Drop for OutputBuffer {
    fn drop(&mut self) {
        give_back(std::mem::take(&mut self.buf));
    }
}

/// A new C-ordered float64 array of `shape` whose memory comes from the pool. Its values are whatever the
/// buffer held (zeros or an earlier call's results): the caller writes every element before Python sees
/// the array.
pub fn array<'py>(py: Python<'py>, shape: &[usize]) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let buf = take(shape.iter().product());
    let ptr = buf.as_ptr();
    // Moving the Vec into its owner does not move its heap buffer, so `ptr` stays valid for the owner's life.
    let owner = Bound::new(py, OutputBuffer { buf })?;
    // SAFETY: `ptr` points to `shape.product()` initialised f64 owned by `owner`, which becomes the
    // array's base and lives as long as the array; nothing else refers to the buffer.
    let view = unsafe { ArrayViewD::from_shape_ptr(IxDyn(shape), ptr) };
    Ok(unsafe { PyArrayDyn::borrow_from_array(&view, owner.into_any()) })
}
