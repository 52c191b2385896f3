//! The static geometry an episode takes place in, as parry2d shapes: the two road
//! edges as segments and the obstacles as cuboids, with the queries the benchmark
//! needs (ray distance, footprint intersection, footprint beyond an edge).

use crate::road::RoadParams;
use crate::scenario::{Scenario, ScenarioParams};
use parry2d_f64::math::{Isometry, Point, Vector, DEFAULT_EPSILON};
use parry2d_f64::query::{intersection_test, Ray, RayCast};
use parry2d_f64::shape::{Cuboid, Segment};

/// How far the edge segments reach along the road either side of x = 0 [m]: beyond
/// anything a 40 m/s car covers in a long episode.
const EDGE_REACH: f64 = 1.0e5;

/// Road edges and obstacles of one episode.
#[derive(Clone, Debug)]
pub struct World {
    edges: [Segment; 2],
    edge_casts: [EdgeCast; 2],
    half_width: f64,
    obstacle_shape: Cuboid,
    obstacles: Vec<Isometry<f64>>,
}

impl World {
    /// Builds the geometry of `scenario` on `road`.
    pub fn new(road: &RoadParams, params: &ScenarioParams, scenario: &Scenario) -> Self {
        let h = road.half_width();
        let edge = |y: f64| Segment::new(Point::new(-EDGE_REACH, y), Point::new(EDGE_REACH, y));
        let half_length = 0.5 * params.obstacle_length;
        let obstacles = scenario
            .obstacles
            .iter()
            .map(|o| Isometry::translation(params.kick_plate_x + o.distance + half_length, road.lane_centre(o.lane)))
            .collect();
        let edges = [edge(-h), edge(h)];
        Self {
            edge_casts: edges.map(|e| EdgeCast::new(&e)),
            edges,
            half_width: h,
            obstacle_shape: Cuboid::new(Vector::new(half_length, 0.5 * params.obstacle_width)),
            obstacles,
        }
    }

    /// Distance [m] from `origin` along the unit direction `dir` to the nearest road
    /// edge or obstacle, capped at `max_range`. An origin inside an obstacle reads 0.
    pub fn ray_distance(&self, origin: (f64, f64), dir: (f64, f64), max_range: f64) -> f64 {
        let ray = Ray::new(Point::new(origin.0, origin.1), Vector::new(dir.0, dir.1));
        let mut best = max_range;
        for (edge, cast) in self.edges.iter().zip(&self.edge_casts) {
            if let Some(t) = cast.cast(edge, &ray, best) {
                best = t;
            }
        }
        self.obstacle_distance(&ray, best)
    }

    /// [`World::ray_distance`] through parry's general segment routine alone, the
    /// reference that `ray_distance` matches bit for bit (`tests/ray_bit_identity.rs`).
    pub fn ray_distance_parry(&self, origin: (f64, f64), dir: (f64, f64), max_range: f64) -> f64 {
        let ray = Ray::new(Point::new(origin.0, origin.1), Vector::new(dir.0, dir.1));
        let mut best = max_range;
        for edge in &self.edges {
            if let Some(t) = edge.cast_local_ray(&ray, best, true) {
                best = t;
            }
        }
        self.obstacle_distance(&ray, best)
    }

    fn obstacle_distance(&self, ray: &Ray, mut best: f64) -> f64 {
        for pose in &self.obstacles {
            if let Some(t) = self.obstacle_shape.cast_ray(pose, ray, best, true) {
                best = t;
            }
        }
        best
    }

    /// True when a box of half extents `half` posed at `pose` intersects an obstacle.
    pub fn hits_obstacle(&self, pose: &Isometry<f64>, half: (f64, f64)) -> bool {
        let body = Cuboid::new(Vector::new(half.0, half.1));
        self.obstacles.iter().any(|o| matches!(intersection_test(pose, &body, o, &self.obstacle_shape), Ok(true)))
    }

    /// True when any corner of a box of half extents `half` at `pose` lies beyond a
    /// road edge.
    pub fn off_road(&self, pose: &Isometry<f64>, half: (f64, f64)) -> bool {
        footprint_corners(pose, half).iter().any(|p| p.y.abs() > self.half_width)
    }

    /// Largest x of any obstacle (its far face) [m], or −∞ without obstacles.
    pub fn last_obstacle_end(&self) -> f64 {
        self.obstacles
            .iter()
            .map(|o| o.translation.x + self.obstacle_shape.half_extents.x)
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// parry's ray–segment cast (`Segment::cast_local_ray`, 2D) with the per-segment
/// terms computed once and the ray's arithmetic in parry's order, so the time of
/// impact has the same bits. It skips parry's per-call normal (a square root and two
/// divisions) and, for a segment behind the ray, both divisions: with a positive
/// denominator the sign of s is the sign of its numerator. Near-parallel rays, and
/// degenerate rays or segments, go to parry itself.
#[derive(Clone, Debug)]
struct EdgeCast {
    /// Segment direction b − a.
    dir: Vector<f64>,
    /// |b − a|².
    len_sq: f64,
    /// parry's unit normal of the segment, or zero when it has none.
    normal: Vector<f64>,
}

impl EdgeCast {
    fn new(edge: &Segment) -> Self {
        Self {
            dir: edge.scaled_direction(),
            len_sq: edge.scaled_direction().norm_squared(),
            normal: edge.normal().map(|n| *n).unwrap_or_else(Vector::zeros),
        }
    }

    /// `edge.cast_local_ray(ray, max_toi, true)`, bit for bit.
    #[inline]
    fn cast(&self, edge: &Segment, ray: &Ray, max_toi: f64) -> Option<f64> {
        // parry's closest_points_line_line_parameters_eps, same operations.
        let r = ray.origin - edge.a;
        let a = ray.dir.norm_squared();
        let e = self.len_sq;
        let f = self.dir.dot(&r);
        let c = ray.dir.dot(&r);
        let b = ray.dir.dot(&self.dir);
        let ae = a * e;
        let denom = ae - b * b;
        // parry calls the lines parallel when denom ≤ ε or ae and b² are within 4 ulp;
        // this margin (2⁻⁴⁵ relative) is safely clear of both.
        if !(a > DEFAULT_EPSILON
            && e > DEFAULT_EPSILON
            && denom > DEFAULT_EPSILON
            && denom > ae * (128.0 * f64::EPSILON))
        {
            return edge.cast_local_ray(ray, max_toi, true);
        }
        let numerator = b * f - c * e;
        if numerator.is_nan() || numerator < 0.0 {
            return None;
        }
        let s = numerator / denom;
        let t = (b * s + f) / e;
        let dot = self.normal.dot(&ray.dir);
        // parry: a hit only with the ray not along the segment (dot > 0 or dot < 0).
        (s <= max_toi && (0.0..=1.0).contains(&t) && dot.abs() > 0.0).then_some(s)
    }
}

/// The four corners of a box of half extents `half` posed at `pose`.
pub fn footprint_corners(pose: &Isometry<f64>, half: (f64, f64)) -> [Point<f64>; 4] {
    [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)].map(|(sx, sy)| pose * Point::new(sx * half.0, sy * half.1))
}
