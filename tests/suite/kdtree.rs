//! The photon kd-tree against brute force: every query's k nearest distances must equal those
//! of a full sort (as multisets, so that ties may pick any of the tied points), the result must
//! be a max-heap, and the tree itself must be a valid left-balanced kd-tree
//! above its buckets. Each query with a finite radius also asks for every point within it
//! (`KdTree::within`), which must find exactly the points that brute force finds, each once.

use foton::math::{Rgb, Vec3};
use foton::photon::kdtree::NARROW_MIN;
use foton::photon::{HashGrid, KdPoint, KdTree, Photon};
use foton::sampler::Sampler;

/// A test point: a position and an id.
#[derive(Clone, Copy, Debug, PartialEq)]
struct P {
    p: [f32; 3],
    id: u32,
}

impl KdPoint for P {
    fn pos(&self) -> [f32; 3] {
        self.p
    }
}

fn points(ps: impl IntoIterator<Item = [f32; 3]>) -> Vec<P> {
    ps.into_iter().enumerate().map(|(i, p)| P { p, id: i as u32 }).collect()
}

/// Squared distance, summed in the same order as the tree does.
fn d2(a: [f32; 3], b: [f32; 3]) -> f32 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

fn uniform(s: &mut Sampler) -> [f32; 3] {
    [s.next_1d(), s.next_1d(), s.next_1d()]
}

/// Runs one query on the tree and checks it against brute force over `pts`.
fn check(tree: &KdTree<P>, pts: &[P], x: [f32; 3], k: usize, r2_max: f32, accept: impl Fn(&P) -> bool + Copy) {
    let mut out = vec![(-1.0, 12345)]; // stale content must be cleared
    let r2 = tree.knn(Vec3::from_array(x), k, r2_max, accept, &mut out);

    // Brute force: every accepted point strictly inside the radius, nearest first, k of them.
    let mut want: Vec<f32> = pts.iter().filter(|p| accept(p)).map(|p| d2(p.p, x)).filter(|&d| d < r2_max).collect();
    want.sort_by(f32::total_cmp);
    want.truncate(k);

    let ctx = format!("x = {x:?}, k = {k}, r2_max = {r2_max}, n = {}", pts.len());
    let mut got: Vec<f32> = out.iter().map(|e| e.0).collect();
    got.sort_by(f32::total_cmp);
    assert_eq!(got, want, "distances differ: {ctx}");

    // Each entry names a distinct accepted point at the distance it reports.
    let mut seen = std::collections::HashSet::new();
    for &(d, i) in &out {
        assert!((i as usize) < tree.len(), "point index {i} out of range: {ctx}");
        assert!(seen.insert(i), "point {i} twice: {ctx}");
        let node = tree.point(i);
        assert!(accept(node), "rejected point returned: {ctx}");
        assert_eq!(d, d2(node.p, x), "wrong distance for point {i}: {ctx}");
    }

    // A max-heap on distance: no child farther than its parent.
    for c in 1..out.len() {
        assert!(out[(c - 1) / 2].0 >= out[c].0, "not a max-heap at {c}: {ctx}");
    }

    // Every point within the radius, each once, at its distance.
    if r2_max.is_finite() {
        let mut got: Vec<(u32, f32)> = Vec::new();
        tree.within(Vec3::from_array(x), r2_max, |p, d| got.push((p.id, d)));
        got.sort_by_key(|e| e.0);
        let want: Vec<(u32, f32)> = pts.iter().map(|p| (p.id, d2(p.p, x))).filter(|&(_, d)| d < r2_max).collect();
        assert_eq!(got, want, "points within the radius differ: {ctx}");
    }

    // The k-th distance when k were found, else the maximum radius.
    if out.len() == k && k > 0 {
        assert_eq!(r2, out[0].0, "return value is not the k-th distance: {ctx}");
    } else {
        assert_eq!(r2, r2_max, "return value is not r2_max: {ctx}");
    }
}

/// Checks the kd-tree property, heap layout and that the tree holds exactly `pts`.
fn check_tree(tree: &KdTree<P>, pts: &[P]) {
    let n = tree.len();
    assert_eq!(n, pts.len());
    assert_eq!(tree.is_empty(), n == 0);
    assert_eq!(tree.points().len(), n);
    // points() is the in-order: a left-to-right walk of the heap meets positions 0, 1, 2, …
    fn walk(tree: &KdTree<P>, i: usize, next: &mut usize) {
        if i <= tree.len() {
            walk(tree, 2 * i, next);
            assert_eq!(tree.position(i as u32), *next, "node {i} is not at its in-order position");
            assert!(std::ptr::eq(tree.node(i as u32), &tree.points()[*next]));
            *next += 1;
            walk(tree, 2 * i + 1, next);
        }
    }
    walk(tree, 1, &mut 0);
    // Same points (by id, with their positions).
    let mut ids: Vec<(u32, [u32; 3])> = tree.points().iter().map(|p| (p.id, p.p.map(f32::to_bits))).collect();
    let mut want: Vec<(u32, [u32; 3])> = pts.iter().map(|p| (p.id, p.p.map(f32::to_bits))).collect();
    ids.sort_unstable();
    want.sort_unstable();
    assert_eq!(ids, want, "the tree does not hold the input points");

    // Every node of the subtree at heap index i, visited with `f`.
    fn subtree(n: usize, i: usize, f: &mut impl FnMut(usize)) {
        if i <= n {
            f(i);
            subtree(n, 2 * i, f);
            subtree(n, 2 * i + 1, f);
        }
    }
    // The subtree of each node: its points' bounding box and their number, bottom-up.
    let mut tight = vec![([0.0f32; 3], [0.0f32; 3], 0usize); n + 1];
    for i in (1..=n).rev() {
        let p = tree.node(i as u32).p;
        let (mut lo, mut hi, mut size) = (p, p, 1);
        for c in [2 * i, 2 * i + 1] {
            if c <= n {
                let (l, h, s) = tight[c];
                for a in 0..3 {
                    lo[a] = lo[a].min(l[a]);
                    hi[a] = hi[a].max(h[a]);
                }
                size += s;
            }
        }
        tight[i] = (lo, hi, size);
    }
    // Each split node splits on the axis of largest extent (the first of equal extents) of its
    // box: the root's and a subtree's of at most NARROW_MIN points are their points' boxes; a
    // larger subtree's is its parent's box cut by the parent's splitting plane.
    fn widest_axes(tree: &KdTree<P>, tight: &[([f32; 3], [f32; 3], usize)], i: usize, (lo, hi): ([f32; 3], [f32; 3])) {
        if !tree.is_split(i as u32) {
            return;
        }
        let e = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        let want: usize = if e[0] >= e[1] && e[0] >= e[2] {
            0
        } else if e[1] >= e[2] {
            1
        } else {
            2
        };
        assert_eq!(usize::from(tree.axis(i as u32)), want, "node {i} does not split its widest axis (extents {e:?})");
        let plane = tree.node(i as u32).p[want];
        for (c, side) in [(2 * i, 0), (2 * i + 1, 1)] {
            let (mut clo, mut chi, size) = tight[c];
            if size > NARROW_MIN {
                (clo, chi) = (lo, hi);
                if side == 0 {
                    chi[want] = plane;
                } else {
                    clo[want] = plane;
                }
            }
            widest_axes(tree, tight, c, (clo, chi));
        }
    }
    if n > 0 {
        widest_axes(tree, &tight, 1, (tight[1].0, tight[1].1));
    }
    for i in 1..=n {
        let node = tree.node(i as u32);
        if !tree.is_split(i as u32) {
            // In a bucket (which queries scan whole), so in no particular order.
            assert_eq!(tree.axis(i as u32), 3, "bucket node {i} has split axis {}", tree.axis(i as u32));
            continue;
        }
        let a = usize::from(tree.axis(i as u32));
        assert!(a < 3, "split node {i} has split axis {a}");
        let v = node.p[a];
        subtree(n, 2 * i, &mut |j| {
            assert!(tree.node(j as u32).p[a] <= v, "left descendant {j} of {i} above the plane");
        });
        subtree(n, 2 * i + 1, &mut |j| {
            assert!(tree.node(j as u32).p[a] >= v, "right descendant {j} of {i} below the plane");
        });
    }
}

fn all(_: &P) -> bool {
    true
}

#[test]
fn random_points_in_a_cube() {
    let mut s = Sampler::new(1, 0, 0);
    let pts = points((0..20_000).map(|_| uniform(&mut s)));
    let tree = KdTree::build(pts.clone());
    check_tree(&tree, &pts);
    for q in 0..300 {
        // Queries inside, and some outside, the cube.
        let u = uniform(&mut s);
        let x = if q % 10 == 0 { u.map(|c| c * 3.0 - 1.0) } else { u };
        for k in [1, 8, 50, 100] {
            check(&tree, &pts, x, k, f32::INFINITY, all);
            check(&tree, &pts, x, k, 0.002, all);
        }
    }
}

#[test]
fn points_on_a_few_planes() {
    // Photons on the walls of a box: one coordinate exactly 0 or 1, plus an oblique plane.
    let mut s = Sampler::new(2, 0, 0);
    let wall = |s: &mut Sampler| {
        let (u, v, w) = (s.next_1d(), s.next_1d(), s.next_u32() % 4);
        match w {
            0 => [0.0, u, v],
            1 => [u, 1.0, v],
            2 => [u, v, 0.0],
            _ => [u, v, 1.0 - 0.5 * u],
        }
    };
    let pts = points((0..30_000).map(|_| wall(&mut s)));
    let tree = KdTree::build(pts.clone());
    check_tree(&tree, &pts);
    for _ in 0..300 {
        let x = wall(&mut s);
        for (k, r2) in [(50, f32::INFINITY), (100, f32::INFINITY), (50, 1e-3), (20, 1e-4)] {
            check(&tree, &pts, x, k, r2, all);
        }
    }
}

#[test]
fn many_duplicate_points() {
    // 5000 points at only 23 positions: ties everywhere, including on the splitting planes.
    let mut s = Sampler::new(3, 0, 0);
    let spots: Vec<[f32; 3]> = (0..23).map(|_| uniform(&mut s).map(|c| (c * 4.0).floor() * 0.25)).collect();
    let pts = points((0..5000).map(|_| spots[(s.next_u32() % 23) as usize]));
    let tree = KdTree::build(pts.clone());
    check_tree(&tree, &pts);
    for q in 0..200 {
        let x = if q % 2 == 0 { spots[q % 23] } else { uniform(&mut s) };
        for k in [1, 50, 300, 1000] {
            check(&tree, &pts, x, k, f32::INFINITY, all);
            check(&tree, &pts, x, k, 0.07, all);
        }
    }
    // All points at one spot.
    let same = points(std::iter::repeat_n([0.5, 0.5, 0.5], 1000));
    let tree = KdTree::build(same.clone());
    check_tree(&tree, &same);
    check(&tree, &same, [0.5, 0.5, 0.5], 50, f32::INFINITY, all);
    check(&tree, &same, [0.5, 0.5, 0.5], 50, 0.0, all);
    check(&tree, &same, [0.6, 0.5, 0.5], 2000, 0.02, all);
}

#[test]
fn collinear_points() {
    let mut s = Sampler::new(4, 0, 0);
    // On an axis, and on an oblique line, with repeats.
    let axis_line = points((0..3000).map(|i| [0.0, (i % 1000) as f32 * 1e-3, 0.0]));
    let oblique = points((0..3000).map(|_| {
        let t = s.next_1d();
        [t, 2.0 * t, -t]
    }));
    for pts in [axis_line, oblique] {
        let tree = KdTree::build(pts.clone());
        check_tree(&tree, &pts);
        for _ in 0..200 {
            let t = s.next_1d();
            let x = [t, 2.0 * t, -t];
            for k in [1, 10, 100] {
                check(&tree, &pts, x, k, f32::INFINITY, all);
                check(&tree, &pts, x, k, 0.01, all);
            }
        }
    }
}

#[test]
fn every_small_tree_shape() {
    // Each size from 1 to 70 gives a different left-balanced shape; k from 1 past n.
    let mut s = Sampler::new(5, 0, 0);
    for n in 1..=70 {
        let pts = points((0..n).map(|_| uniform(&mut s)));
        let tree = KdTree::build(pts.clone());
        check_tree(&tree, &pts);
        for _ in 0..20 {
            let x = uniform(&mut s);
            for k in [1, 2, 3, n / 2 + 1, n, n + 1] {
                check(&tree, &pts, x, k, f32::INFINITY, all);
                check(&tree, &pts, x, k, 0.1, all);
            }
        }
    }
}

#[test]
fn k_larger_than_n_returns_every_point_and_r2_max() {
    let mut s = Sampler::new(6, 0, 0);
    let pts = points((0..37).map(|_| uniform(&mut s)));
    let tree = KdTree::build(pts.clone());
    let mut out = Vec::new();
    let r2 = tree.knn(Vec3::splat(0.5), 100, 9.0, |_| true, &mut out);
    assert_eq!(out.len(), 37);
    assert_eq!(r2, 9.0);
    check(&tree, &pts, [0.5; 3], 100, 9.0, all);
    check(&tree, &pts, [0.5; 3], 100, f32::INFINITY, all);
}

#[test]
fn an_empty_tree() {
    let tree: KdTree<P> = KdTree::build(Vec::new());
    assert_eq!(tree.len(), 0);
    assert!(tree.is_empty());
    assert!(tree.points().is_empty());
    let mut out = vec![(1.0, 1)];
    assert_eq!(tree.knn(Vec3::ZERO, 10, 4.0, |_| true, &mut out), 4.0);
    assert!(out.is_empty());
    check(&tree, &[], [0.0; 3], 10, f32::INFINITY, all);
}

#[test]
fn points_with_non_finite_coordinates_are_left_out() {
    let mut s = Sampler::new(3, 1, 4);
    let mut all_pts: Vec<[f32; 3]> = (0..5000).map(|_| uniform(&mut s)).collect();
    for (i, bad) in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY].into_iter().enumerate() {
        for j in 0..50 {
            all_pts[(i * 1000 + j * 7) % 5000][j % 3] = bad;
        }
    }
    let pts = points(all_pts);
    let tree = KdTree::build(pts.clone());
    let finite: Vec<P> = pts.into_iter().filter(|p| p.p.iter().all(|x| x.is_finite())).collect();
    assert_eq!(tree.len(), finite.len());
    check_tree(&tree, &finite);
    for _ in 0..50 {
        check(&tree, &finite, uniform(&mut s), 20, f32::INFINITY, all);
    }
}

#[test]
fn a_single_point_and_k_zero() {
    let pts = points([[1.0, 2.0, 3.0]]);
    let tree = KdTree::build(pts.clone());
    check_tree(&tree, &pts);
    check(&tree, &pts, [0.0; 3], 1, f32::INFINITY, all);
    check(&tree, &pts, [0.0; 3], 5, 100.0, all);
    let mut out = vec![(1.0, 1)];
    assert_eq!(tree.knn(Vec3::ZERO, 0, 100.0, |_| true, &mut out), 100.0);
    assert!(out.is_empty());
}

#[test]
fn a_radius_that_excludes_everything() {
    let mut s = Sampler::new(7, 0, 0);
    let pts = points((0..5000).map(|_| uniform(&mut s)));
    let tree = KdTree::build(pts.clone());
    let mut out = Vec::new();
    // The nearest point to (5, 5, 5) is more than 4 away (16 squared).
    let r2 = tree.knn(Vec3::splat(5.0), 50, 16.0, |_| true, &mut out);
    assert!(out.is_empty());
    assert_eq!(r2, 16.0);
    // A zero radius excludes even a point at distance 0 (the radius is exclusive).
    let r2 = tree.knn(Vec3::from_array(pts[17].p), 50, 0.0, |_| true, &mut out);
    assert!(out.is_empty());
    assert_eq!(r2, 0.0);
    for _ in 0..50 {
        check(&tree, &pts, uniform(&mut s).map(|c| c + 3.0), 10, 1.0, all);
    }
}

#[test]
fn the_accept_predicate_filters() {
    let mut s = Sampler::new(8, 0, 0);
    let pts = points((0..20_000).map(|_| uniform(&mut s)));
    let tree = KdTree::build(pts.clone());
    let even = |p: &P| p.id.is_multiple_of(2);
    let rare = |p: &P| p.id.is_multiple_of(97);
    let none = |_: &P| false;
    for _ in 0..200 {
        let x = uniform(&mut s);
        for k in [1, 50, 100] {
            check(&tree, &pts, x, k, f32::INFINITY, even);
            check(&tree, &pts, x, k, 0.01, even);
            check(&tree, &pts, x, k, f32::INFINITY, rare);
            check(&tree, &pts, x, k, 0.05, rare);
        }
        check(&tree, &pts, x, 10, f32::INFINITY, none);
    }
}

#[test]
fn a_parallel_build_of_a_large_tree() {
    // Large enough for the parallel split; the tree must be valid and match brute force.
    let mut s = Sampler::new(9, 0, 0);
    let pts = points((0..200_000).map(|i| {
        let u = uniform(&mut s);
        // Half on a plane, half in the volume.
        if i % 2 == 0 { [u[0], 0.25, u[2]] } else { u }
    }));
    let tree = KdTree::build(pts.clone());
    check_tree(&tree, &pts);
    for _ in 0..40 {
        let x = uniform(&mut s);
        check(&tree, &pts, x, 100, f32::INFINITY, all);
        check(&tree, &pts, [x[0], 0.25, x[2]], 50, 1e-4, all);
    }
}

#[test]
fn a_tree_large_enough_for_cut_boxes() {
    // Children of more than NARROW_MIN points take their parent's box cut by the plane. Here
    // the root splits x ∈ [0, 1.6] near 0.8, and the points with x < 0.9 lie within y < 0.2, so
    // its left child splits along y by its cut box (extents 0.8, 1, 0.9) but would split along
    // z by its own (0.8, 0.2, 0.9).
    let mut s = Sampler::new(11, 0, 0);
    let pts = points((0..2 * NARROW_MIN + 5000).map(|i| {
        let u = uniform(&mut s);
        let x = 1.6 * u[0];
        let y = if x < 0.9 { 0.2 * u[1] } else { u[1] };
        // Half on the plane z = 0.45, half in the volume.
        [x, y, if i % 2 == 0 { 0.45 } else { 0.9 * u[2] }]
    }));
    let tree = KdTree::build(pts.clone());
    assert_eq!((tree.axis(1), tree.axis(2)), (0, 1), "the root's left child does not use its cut box");
    check_tree(&tree, &pts);
    for _ in 0..20 {
        let x = uniform(&mut s);
        check(&tree, &pts, x, 100, f32::INFINITY, all);
        check(&tree, &pts, [x[0], x[1], 0.45], 50, 1e-4, all);
    }
}

#[test]
fn photons_are_kd_points() {
    // The renderer's own record: positions survive the build, and the split axes are set.
    let mut s = Sampler::new(10, 0, 0);
    let ph: Vec<Photon> =
        (0..2000).map(|_| Photon::new(Vec3::from_array(uniform(&mut s)), Vec3::Z, Vec3::Z, Rgb::ONE, 1)).collect();
    let tree = KdTree::build(ph.clone());
    assert_eq!(tree.len(), ph.len());
    let x = Vec3::splat(0.5);
    let mut out = Vec::new();
    let r2 = tree.knn(x, 20, f32::INFINITY, |_| true, &mut out);
    let mut want: Vec<f32> = ph.iter().map(|p| d2(p.p, x.to_array())).collect();
    want.sort_by(f32::total_cmp);
    let mut got: Vec<f32> = out.iter().map(|e| e.0).collect();
    got.sort_by(f32::total_cmp);
    assert_eq!(got, want[..20]);
    assert_eq!(r2, want[19]);
    for i in 1..=tree.len() as u32 {
        let a = tree.axis(i);
        assert_eq!(a == 3, !tree.is_split(i), "node {i}: axis {a}");
    }
}

/// The hashed grid's fixed-radius query against brute force: uniform points, points on planes,
/// duplicates and non-finite points, with radii from a fraction of a cell to many cells (where
/// a sphere's cells share buckets, and where it covers more cells than there are points).
#[test]
fn the_hashed_grid_finds_every_point_within_the_radius_once() {
    let mut s = Sampler::new(11, 0, 0);
    let mut pts = points((0..5000).map(|i| match i % 3 {
        0 => uniform(&mut s),
        1 => [s.next_1d(), 0.25, s.next_1d()],
        _ => [0.5, 0.5, (s.next_u32() % 7) as f32 * 0.1],
    }));
    pts.push(P { p: [f32::NAN, 0.0, 0.0], id: 5000 });
    pts.push(P { p: [0.0, f32::INFINITY, 0.0], id: 5001 });
    for cell in [0.01, 0.05, 0.2, 3.0] {
        let grid = HashGrid::build(&pts, cell);
        assert_eq!(grid.len(), 5000, "non-finite points are left out");
        for q in 0..60 {
            let x = if q % 4 == 0 { pts[q].p } else { uniform(&mut s).map(|c| c * 1.2 - 0.1) };
            for r in [0.3 * cell, 0.5 * cell, 2.5 * cell, 0.8, 40.0] {
                let r2 = r * r;
                let mut got: Vec<(u32, f32)> = Vec::new();
                grid.within(Vec3::from_array(x), r2, |p, d| got.push((p.id, d)));
                got.sort_by_key(|e| e.0);
                let want: Vec<(u32, f32)> = pts.iter().map(|p| (p.id, d2(p.p, x))).filter(|&(_, d)| d < r2).collect();
                assert_eq!(got, want, "cell {cell}, x = {x:?}, r = {r}");
            }
        }
    }
    let empty: HashGrid<P> = HashGrid::build(&[], 1.0);
    empty.within(Vec3::ZERO, 1.0, |_, _| panic!("an empty grid has no points"));
}

/// A grid of many buckets (their starts are found by several work items): every point is
/// found by a query at its own position, and queries between points find what brute force
/// finds.
#[test]
fn a_hashed_grid_of_many_buckets_finds_every_point() {
    let mut s = Sampler::new(13, 0, 0);
    let pts = points((0..70_000).map(|_| uniform(&mut s)));
    let cell = 0.02;
    let grid = HashGrid::build(&pts, cell);
    assert_eq!(grid.len(), pts.len());
    let tiny = (0.1 * cell).powi(2);
    for p in pts.iter().step_by(7) {
        let mut found = Vec::new();
        grid.within(Vec3::from_array(p.p), tiny, |q, _| found.push(q.id));
        assert!(found.contains(&p.id), "point {} at {:?} is not found at its own position", p.id, p.p);
    }
    let mut seen = 0;
    for _ in 0..300 {
        let x = uniform(&mut s);
        let r2 = (1.5 * cell).powi(2);
        let mut got: Vec<u32> = Vec::new();
        grid.within(Vec3::from_array(x), r2, |p, _| got.push(p.id));
        let mut sorted = got.clone();
        sorted.sort_unstable();
        let want: Vec<u32> = pts.iter().filter(|p| d2(p.p, x) < r2).map(|p| p.id).collect();
        assert_eq!(sorted, want, "x = {x:?}");
        seen += got.len();
    }
    assert!(seen > 1000, "the queries must find points ({seen})");
}

#[test]
fn a_rebuilt_hashed_grid_is_the_grid_built_afresh() {
    let mut s = Sampler::new(12, 0, 0);
    let many = points((0..3000).map(|_| uniform(&mut s)));
    let few = points((0..700).map(|_| uniform(&mut s).map(|c| c * 0.5)));
    let mut grid = HashGrid::build(&many, 0.02);
    for (pts, cell) in [(&few, 0.1), (&many, 0.05), (&few, 0.01)] {
        grid.rebuild(pts, cell);
        let fresh = HashGrid::build(pts, cell);
        assert_eq!(grid.len(), fresh.len());
        for q in 0..40 {
            let x = Vec3::from_array(uniform(&mut s));
            let r2 = (cell * (0.2 + 0.02 * q as f32)).powi(2);
            let (mut a, mut b) = (Vec::new(), Vec::new());
            grid.within(x, r2, |p, d| a.push((p.id, d)));
            fresh.within(x, r2, |p, d| b.push((p.id, d)));
            assert_eq!(a, b, "the same points in the same order, cell {cell}");
        }
    }
}
