//! Affine/projective transforms with their inverse, as pbrt-v3's `Transform`.

use glam::{Mat4, Vec3, Vec4};

/// A transform and its inverse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// The matrix (acting on column vectors).
    pub m: Mat4,
    /// Its inverse.
    pub m_inv: Mat4,
}

impl Transform {
    /// The identity.
    pub const IDENTITY: Transform = Transform {
        m: Mat4::IDENTITY,
        m_inv: Mat4::IDENTITY,
    };

    /// From a matrix; `None` if it is singular or not finite.
    pub fn new(m: Mat4) -> Option<Transform> {
        let det = m.determinant();
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let m_inv = m.inverse();
        if !m_inv.is_finite() {
            return None;
        }
        Some(Transform { m, m_inv })
    }
    /// From the parser's row-major f64 matrix (p' = M p), inverting in f64 for accuracy.
    pub fn from_rows_f64(rows: &[[f64; 4]; 4]) -> Option<Transform> {
        let to_mat = |r: &[[f64; 4]; 4]| {
            Mat4::from_cols_array_2d(&[
                [r[0][0] as f32, r[1][0] as f32, r[2][0] as f32, r[3][0] as f32],
                [r[0][1] as f32, r[1][1] as f32, r[2][1] as f32, r[3][1] as f32],
                [r[0][2] as f32, r[1][2] as f32, r[2][2] as f32, r[3][2] as f32],
                [r[0][3] as f32, r[1][3] as f32, r[2][3] as f32, r[3][3] as f32],
            ])
        };
        let m = to_mat(rows);
        let dm = glam::DMat4::from_cols_array_2d(&[
            [rows[0][0], rows[1][0], rows[2][0], rows[3][0]],
            [rows[0][1], rows[1][1], rows[2][1], rows[3][1]],
            [rows[0][2], rows[1][2], rows[2][2], rows[3][2]],
            [rows[0][3], rows[1][3], rows[2][3], rows[3][3]],
        ]);
        let det = dm.determinant();
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let inv = dm.inverse();
        let c = inv.to_cols_array_2d();
        let m_inv = Mat4::from_cols_array_2d(&c.map(|col| col.map(|v| v as f32)));
        Some(Transform { m, m_inv })
    }
    /// The inverse transform.
    pub fn inverse(&self) -> Transform {
        Transform {
            m: self.m_inv,
            m_inv: self.m,
        }
    }
    /// `self ∘ other` (apply `other` first).
    pub fn compose(&self, other: &Transform) -> Transform {
        Transform {
            m: self.m * other.m,
            m_inv: other.m_inv * self.m_inv,
        }
    }
    /// Transforms a point (with the projective divide).
    #[inline]
    pub fn point(&self, p: Vec3) -> Vec3 {
        let v = self.m * Vec4::new(p.x, p.y, p.z, 1.0);
        if v.w == 1.0 {
            v.truncate()
        } else {
            v.truncate() / v.w
        }
    }
    /// Transforms a direction.
    #[inline]
    pub fn vector(&self, v: Vec3) -> Vec3 {
        self.m.transform_vector3(v)
    }
    /// Transforms a normal (by the inverse transpose).
    #[inline]
    pub fn normal(&self, n: Vec3) -> Vec3 {
        self.m_inv.transpose().transform_vector3(n)
    }
    /// True if the transform changes the handedness of the coordinate system.
    pub fn swaps_handedness(&self) -> bool {
        let m3 = glam::Mat3::from_mat4(self.m);
        m3.determinant() < 0.0
    }
}
