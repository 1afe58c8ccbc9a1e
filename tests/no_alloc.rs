//! The online segmenters allocate nothing per frame after construction: checked with a
//! counting global allocator (this test binary only) that counts on the test's own thread,
//! so the test harness's threads cannot make it fail.

use bevy_mocap_seg::analysis::AnalysisOptions;
use bevy_mocap_seg::analysis::live::LiveAnalyzer;
use bevy_mocap_seg::segment::{Derivative, MultiSegmenter, OnlineSegmenter, SegmentParams};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn count() {
    if COUNTING.with(|c| c.get()) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn pushing_frames_does_not_allocate() {
    let dim = 93;
    let mut seg = OnlineSegmenter::new(SegmentParams::new(240, 59, 0.0).unwrap(), dim).unwrap();
    let levels = [SegmentParams::new(300, 75, 0.0).unwrap(), SegmentParams::new(40, 9, 0.0).unwrap()];
    let mut multi = MultiSegmenter::new(&levels, dim).unwrap();
    let mut diff = Derivative::new(1, dim).unwrap();
    // the whole default pipeline, body features and peak pickers included (skeleton: a root
    // with 30 children), after its first frame
    let parents: Vec<Option<usize>> = (0..dim / 3).map(|i| if i == 0 { None } else { Some(0) }).collect();
    let mut live = LiveAnalyzer::new(&AnalysisOptions::default(), &levels, dim / 3, Some(parents)).unwrap();
    let mut pos: Vec<f64> = (0..dim).map(|i| i as f64 * 0.1).collect();
    live.push(&pos);
    let mut found = 0usize;
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    for t in 0..2000 {
        for (i, p) in pos.iter_mut().enumerate() {
            *p = ((t * (i + 1)) as f64 * 0.01).sin() * if (t / 300) % 2 == 0 { 1.0 } else { 3.0 };
        }
        let f = diff.push(&pos);
        found += seg.push(f).is_some() as usize;
        found += multi.push(f).iter().filter(|s| s.boundary.is_some()).count();
        found += live.push(&pos).len();
    }
    COUNTING.with(|c| c.set(false));
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert_eq!(after - before, 0, "allocations while pushing 2000 frames");
    assert!(found > 0, "the input has regime changes to find");
}
