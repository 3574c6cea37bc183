//! Unit tests of the render driver's passes.

use super::*;

#[test]
fn passes_cover_the_samples_once() {
    for spp in [1, 2, 3, 7, 64, 100, 1000] {
        let r = pass_ranges(spp);
        assert_eq!(r.first().unwrap().0, 0);
        assert_eq!(r.last().unwrap().1, spp);
        for w in r.windows(2) {
            assert_eq!(w[0].1, w[1].0);
        }
    }
    let ends: Vec<u32> = passes(300).map(|p| p.1).collect();
    assert_eq!(ends, vec![1, 2, 4, 8, 16, 32, 64, 128, 192, 256, 300]);
    // Unbounded renders (a time budget) are lazy and never overflow.
    let mut p = passes(u32::MAX);
    assert_eq!(p.nth(1000), Some((64 * 994, 64 * 995)));
    assert_eq!(passes(u32::MAX).last().unwrap().1, u32::MAX);
    let ends: Vec<u32> = passes_capped(20, 4).map(|p| p.1).collect();
    assert_eq!(ends, vec![1, 2, 4, 8, 12, 16, 20]);
}

#[test]
fn adaptive_criterion() {
    let a = Adaptive::new(0.1, 64);
    assert_eq!(a.min_samples, 16);
    assert_eq!(Adaptive::default_min_samples(4096), 256);
    assert_eq!(Adaptive::default_min_samples(4), 4);
    let mut w = Welford::default();
    for _ in 0..15 {
        w.push(1.0);
    }
    assert!(!a.converged(&w), "below the minimum");
    w.push(1.0);
    assert!(a.converged(&w), "no variance");
    // Mean 0.5, sd 0.5: relative standard error 1/sqrt(n).
    let mut w = Welford::default();
    for i in 0..64 {
        w.push((i % 2) as f64);
    }
    assert!(!a.converged(&w), "{}", w.std_error() / w.mean);
    for i in 0..64 {
        w.push((i % 2) as f64);
    }
    assert!(a.converged(&w), "{}", w.std_error() / w.mean);
    // Black pixels stop at the minimum.
    let mut w = Welford::default();
    (0..16).for_each(|_| w.push(0.0));
    assert!(a.converged(&w));
}
