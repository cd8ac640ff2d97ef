//! The per-tick path never allocates: a counting global allocator watches the pipeline step run on
//! every benchmark scenario (hover, aggressive back-and-forth, Fig. 9 saturation), in f32 and f64.

#[path = "../benches/common/mod.rs"]
mod common;

use common::{Fixture, Scenario};
use rotormix::Real;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Counts, per thread, the allocations made while that thread armed it (the test harness and the
/// other test run on their own threads and allocate too).
struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    if ARMED.with(Cell::get) {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations_during(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    ARMED.with(|a| a.set(true));
    f();
    ARMED.with(|a| a.set(false));
    ALLOCATIONS.with(Cell::get) - before
}

fn steps_allocate_nothing<T: Real>() {
    // Fixture::new is boxed so its tables live on the heap, outside the counted section.
    let fx = Box::new(Fixture::<T>::new());
    for s in Scenario::ALL {
        let mut p = fx.pipeline(s);
        let inputs = &fx.inputs[s as usize];
        let mut ok = 0usize;
        let n = allocations_during(|| {
            for _ in 0..40 {
                for i in inputs.iter() {
                    ok += usize::from(std::hint::black_box(p.step(std::hint::black_box(i))).is_ok());
                }
            }
        });
        assert_eq!(n, 0, "{}: the pipeline step allocated {n} times", s.name());
        assert_eq!(ok, 40 * inputs.len(), "{}: every step of the scenario succeeds", s.name());
    }
    // The counter does see allocations (the test would be vacuous otherwise).
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 16]))) > 0);
}

#[test]
fn pipeline_step_never_allocates_f32() {
    steps_allocate_nothing::<f32>();
}

#[test]
fn pipeline_step_never_allocates_f64() {
    steps_allocate_nothing::<f64>();
}
