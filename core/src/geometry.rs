//! Poses, points and the polar coordinates of a point relative to the robot (Eqs. 5-6).

use core::f32::consts::{PI, TAU};

/// A point in the world frame (metres).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Point {
    pub x: f32,
    pub y: f32,
}

impl Point {
    pub const fn new(x: f32, y: f32) -> Self {
        Point { x, y }
    }

    pub fn distance(self, other: Point) -> f32 {
        libm::hypotf(other.x - self.x, other.y - self.y)
    }
}

/// The distance from `p` to the closest point of the segment `a`-`b` (a point when `a` = `b`).
pub fn segment_distance(a: Point, b: Point, p: Point) -> f32 {
    let (ex, ey) = (b.x - a.x, b.y - a.y);
    let (px, py) = (p.x - a.x, p.y - a.y);
    let len2 = ex * ex + ey * ey;
    let s = if len2 > 0.0 {
        ((px * ex + py * ey) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    libm::hypotf(px - s * ex, py - s * ey)
}

/// The robot's pose: position ρ_r = (x_r, y_r) and heading φ_r, in the world frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    pub x: f32,
    pub y: f32,
    /// Heading in (-π, π].
    pub phi: f32,
}

impl Pose {
    pub const fn new(x: f32, y: f32, phi: f32) -> Self {
        Pose { x, y, phi }
    }

    pub fn position(&self) -> Point {
        Point::new(self.x, self.y)
    }

    /// The polar coordinates of a world point relative to this pose: Eqs. 5-6, with the paper's
    /// arctan((y - y_r)/(x - x_r)) read as the four-quadrant atan2.
    pub fn polar_of(&self, p: Point) -> Polar {
        let dx = p.x - self.x;
        let dy = p.y - self.y;
        Polar {
            d: libm::hypotf(dx, dy),
            phi: wrap_angle(libm::atan2f(dy, dx) - self.phi),
        }
    }

    /// A world-frame vector (a velocity) in this pose's frame: x ahead, y to the left.
    pub fn to_own_frame(&self, v: Point) -> Point {
        let (s, c) = (libm::sinf(self.phi), libm::cosf(self.phi));
        Point::new(c * v.x + s * v.y, c * v.y - s * v.x)
    }

    /// A world point in this pose's frame (x ahead, y to the left): the inverse of [`Pose::to_world`].
    pub fn to_local(&self, p: Point) -> Point {
        self.to_own_frame(Point::new(p.x - self.x, p.y - self.y))
    }

    /// A point of this pose's frame in the world (the frame the pose is given in).
    pub fn to_world(&self, p: Point) -> Point {
        let (s, c) = (libm::sinf(self.phi), libm::cosf(self.phi));
        Point::new(self.x + c * p.x - s * p.y, self.y + s * p.x + c * p.y)
    }

    /// The world point at polar coordinates `q` relative to this pose (the inverse of [`Pose::polar_of`]).
    pub fn point_at(&self, q: Polar) -> Point {
        let a = self.phi + q.phi;
        Point::new(self.x + q.d * libm::cosf(a), self.y + q.d * libm::sinf(a))
    }
}

/// A point in the robot's frame as distance d and direction φ (0 straight ahead, positive to the left).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Polar {
    pub d: f32,
    /// In (-π, π].
    pub phi: f32,
}

impl Polar {
    pub const fn new(d: f32, phi: f32) -> Self {
        Polar { d, phi }
    }

    /// The same point in Cartesian coordinates of the robot's frame.
    pub fn to_point(self) -> Point {
        Point::new(self.d * libm::cosf(self.phi), self.d * libm::sinf(self.phi))
    }
}

/// Wraps an angle to (-π, π] (π itself stays π; -π becomes π). Non-finite input gives NaN.
pub fn wrap_angle(a: f32) -> f32 {
    // fmod is exact, so this is the same on every target.
    let mut w = a % TAU;
    if w > PI {
        w -= TAU;
    } else if w <= -PI {
        w += TAU;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_keeps_the_half_open_interval() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert_eq!(wrap_angle(0.0), 0.0);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-5);
        assert!((wrap_angle(-0.5 * PI - 4.0 * TAU) + 0.5 * PI).abs() < 1e-5);
        for i in -2000..2000 {
            let w = wrap_angle(i as f32 * 0.0137);
            assert!(w > -PI && w <= PI, "{i}: {w}");
        }
        assert!(wrap_angle(f32::NAN).is_nan());
        assert!(wrap_angle(f32::INFINITY).is_nan());
    }

    #[test]
    fn polar_of_a_point() {
        let pose = Pose::new(1.0, 1.0, PI / 2.0);
        let q = pose.polar_of(Point::new(1.0, 3.0));
        assert!((q.d - 2.0).abs() < 1e-6 && q.phi.abs() < 1e-6);
        let q = pose.polar_of(Point::new(0.0, 1.0));
        assert!((q.d - 1.0).abs() < 1e-6 && (q.phi - PI / 2.0).abs() < 1e-6);
        let q = pose.polar_of(Point::new(1.0, 0.0));
        assert!((q.phi - PI).abs() < 1e-6 || (q.phi + PI).abs() < 1e-6);
        let back = pose.point_at(pose.polar_of(Point::new(-2.0, 5.0)));
        assert!((back.x + 2.0).abs() < 1e-5 && (back.y - 5.0).abs() < 1e-5);
    }
}
