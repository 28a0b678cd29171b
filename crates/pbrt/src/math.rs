//! 4×4 matrices as pbrt-v3 uses them: row-major storage, acting on column vectors
//! (`p' = M p`), so `m[r][3]` holds the translation.

/// A 4×4 matrix, row-major (`m[row][col]`), acting on column vectors: `p' = M p`.
pub type Matrix4 = [[f64; 4]; 4];

/// The identity matrix.
pub const IDENTITY: Matrix4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// The identity matrix (same as [`IDENTITY`]).
pub fn identity() -> Matrix4 {
    IDENTITY
}

/// The matrix product `a · b` (apply `b` first, then `a`).
pub fn mul(a: &Matrix4, b: &Matrix4) -> Matrix4 {
    let mut r = [[0.0; 4]; 4];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

/// The transpose of `m`.
pub fn transpose(m: &Matrix4) -> Matrix4 {
    let mut r = [[0.0; 4]; 4];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = m[j][i];
        }
    }
    r
}

/// The inverse of a general 4×4 matrix (Gauss–Jordan elimination with partial pivoting).
///
/// Returns `None` if the matrix is singular (a pivot is zero or not finite).
pub fn inverse(m: &Matrix4) -> Option<Matrix4> {
    let mut a = *m;
    let mut inv = IDENTITY;
    for c in 0..4 {
        let mut piv = c;
        for r in c + 1..4 {
            if a[r][c].abs() > a[piv][c].abs() {
                piv = r;
            }
        }
        let p = a[piv][c];
        if p == 0.0 || !p.is_finite() {
            return None;
        }
        a.swap(c, piv);
        inv.swap(c, piv);
        let s = 1.0 / p;
        for j in 0..4 {
            a[c][j] *= s;
            inv[c][j] *= s;
        }
        for r in 0..4 {
            if r != c {
                let f = a[r][c];
                if f != 0.0 {
                    for j in 0..4 {
                        a[r][j] -= f * a[c][j];
                        inv[r][j] -= f * inv[c][j];
                    }
                }
            }
        }
    }
    if inv.iter().flatten().all(|v| v.is_finite()) {
        Some(inv)
    } else {
        None
    }
}

/// A translation by `d` (pbrt-v3 `Translate`).
pub fn translate(d: [f64; 3]) -> Matrix4 {
    [
        [1.0, 0.0, 0.0, d[0]],
        [0.0, 1.0, 0.0, d[1]],
        [0.0, 0.0, 1.0, d[2]],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

/// A non-uniform scale (pbrt-v3 `Scale`).
pub fn scale(s: [f64; 3]) -> Matrix4 {
    [
        [s[0], 0.0, 0.0, 0.0],
        [0.0, s[1], 0.0, 0.0],
        [0.0, 0.0, s[2], 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

/// A rotation by `theta_deg` degrees about `axis` (normalised here), counter-clockwise when
/// looking down the axis towards the origin, as pbrt-v3's `Rotate`.
///
/// Returns `None` if the axis has zero (or non-finite) length.
pub fn rotate(theta_deg: f64, axis: [f64; 3]) -> Option<Matrix4> {
    let len = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    if len == 0.0 || !len.is_finite() {
        return None;
    }
    let (x, y, z) = (axis[0] / len, axis[1] / len, axis[2] / len);
    let (s, c) = theta_deg.to_radians().sin_cos();
    let t = 1.0 - c;
    Some([
        [x * x + (1.0 - x * x) * c, x * y * t - z * s, x * z * t + y * s, 0.0],
        [x * y * t + z * s, y * y + (1.0 - y * y) * c, y * z * t - x * s, 0.0],
        [x * z * t - y * s, y * z * t + x * s, z * z + (1.0 - z * z) * c, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ])
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalize(a: [f64; 3]) -> Option<[f64; 3]> {
    let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if l == 0.0 || !l.is_finite() {
        None
    } else {
        Some([a[0] / l, a[1] / l, a[2] / l])
    }
}

/// pbrt-v3's `LookAt`: the **world→camera** matrix of a camera at `pos` looking at `look` with
/// `up` roughly up. Camera space is left-handed: x = normalize(up × dir) (right on screen),
/// y = dir × x (up), z = dir (forward).
///
/// Returns `None` if `pos == look`, or `up` is zero or parallel to the viewing direction.
pub fn look_at(pos: [f64; 3], look: [f64; 3], up: [f64; 3]) -> Option<Matrix4> {
    let dir = normalize(sub(look, pos))?;
    let right = normalize(cross(normalize(up)?, dir))?;
    let new_up = cross(dir, right);
    let camera_to_world = [
        [right[0], new_up[0], dir[0], pos[0]],
        [right[1], new_up[1], dir[1], pos[1]],
        [right[2], new_up[2], dir[2], pos[2]],
        [0.0, 0.0, 0.0, 1.0],
    ];
    inverse(&camera_to_world)
}

/// pbrt-v3's `Perspective(fov, n, f)`: the camera→screen projection with `fov` in degrees,
/// mapping z = n to 0 and z = f to 1 after the homogeneous divide, and scaling x and y by
/// `1 / tan(fov / 2)`.
pub fn perspective(fov_deg: f64, n: f64, f: f64) -> Matrix4 {
    let persp = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, f / (f - n), -f * n / (f - n)],
        [0.0, 0.0, 1.0, 0.0],
    ];
    let inv_tan = 1.0 / (fov_deg.to_radians() / 2.0).tan();
    mul(&scale([inv_tan, inv_tan, 1.0]), &persp)
}

/// Applies `m` to the point `p` (w = 1), dividing by the resulting w if it is not 1.
pub fn transform_point(m: &Matrix4, p: [f64; 3]) -> [f64; 3] {
    let mut r = [0.0; 4];
    for (i, v) in r.iter_mut().enumerate() {
        *v = m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2] + m[i][3];
    }
    if r[3] == 1.0 || r[3] == 0.0 {
        [r[0], r[1], r[2]]
    } else {
        [r[0] / r[3], r[1] / r[3], r[2] / r[3]]
    }
}

/// Applies the upper-left 3×3 of `m` to the vector `v` (w = 0).
pub fn transform_vector(m: &Matrix4, v: [f64; 3]) -> [f64; 3] {
    let mut r = [0.0; 3];
    for (i, o) in r.iter_mut().enumerate() {
        *o = m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2];
    }
    r
}

/// Transforms the normal `n` by `m`, i.e. multiplies by the transposed inverse of `m`
/// (`None` if `m` is singular).
pub fn transform_normal(m: &Matrix4, n: [f64; 3]) -> Option<[f64; 3]> {
    let inv = inverse(m)?;
    Some(transform_vector(&transpose(&inv), n))
}

/// The determinant of the upper-left 3×3 block; negative if `m` flips handedness (pbrt-v3's
/// `SwapsHandedness`).
pub fn det3(m: &Matrix4) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}
