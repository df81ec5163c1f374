//! A borrowed view of an OCT volume in any memory order, and the voxel geometry.
//!
//! A volume is indexed (x, y, z) with z the depth, growing away from the objective. Voxel
//! (i, j, k) sits at (i*dx, j*dy, k*dz) µm. The samples live in one contiguous `f32` buffer in
//! any axis order: `strides[d]` is the step in the buffer for one voxel along axis d. The fast
//! path is z-contiguous memory (`strides[2] == 1`: C-ordered (x, y, z) arrays and Thorlabs
//! `.oct` data, which is stored Z fastest), where every A-scan is one contiguous slice; any
//! other order is read through its strides without a copy.
//!
//! Samples are `f32` (dB, or any monotone scale), or the 8- and 16-bit log intensities that
//! scanners write; integer A-scans are converted to `f32` one A-scan at a time, in the cache.

use crate::error::{OctError, Result};

/// The sample buffer of a volume, in one of the types scanners write.
#[derive(Debug, Clone, Copy)]
pub enum Samples<'a> {
    /// 32-bit floats (dB or any monotone scale; -inf means "no signal").
    F32(&'a [f32]),
    /// 8-bit log intensity.
    U8(&'a [u8]),
    /// 16-bit log intensity.
    U16(&'a [u16]),
}

impl Samples<'_> {
    fn len(&self) -> usize {
        match self {
            Samples::F32(d) => d.len(),
            Samples::U8(d) => d.len(),
            Samples::U16(d) => d.len(),
        }
    }

    #[inline]
    fn get(&self, i: usize) -> f32 {
        match self {
            Samples::F32(d) => d[i],
            Samples::U8(d) => f32::from(d[i]),
            Samples::U16(d) => f32::from(d[i]),
        }
    }
}

/// A read-only OCT volume: samples in dB (any monotone scale works), shape (nx, ny, nz).
#[derive(Debug, Clone, Copy)]
pub struct VolumeView<'a> {
    data: Samples<'a>,
    shape: [usize; 3],
    strides: [usize; 3],
    voxel_um: [f64; 3],
}

impl<'a> VolumeView<'a> {
    /// Wraps `data` with `shape` (nx, ny, nz), element `strides` per axis and voxel size (µm).
    ///
    /// Fails if a size is zero, the strides address memory past the buffer, two axes alias the
    /// same memory, or a voxel size is not finite and positive.
    pub fn new(
        data: &'a [f32],
        shape: [usize; 3],
        strides: [usize; 3],
        voxel_um: [f64; 3],
    ) -> Result<Self> {
        Self::of(Samples::F32(data), shape, strides, voxel_um)
    }

    /// [`VolumeView::new`] for a buffer of any sample type.
    pub fn of(
        data: Samples<'a>,
        shape: [usize; 3],
        strides: [usize; 3],
        voxel_um: [f64; 3],
    ) -> Result<Self> {
        if shape.contains(&0) {
            return Err(OctError::Shape {
                name: "volume",
                expected: "a non-empty 3-D volume (nx, ny, nz)".into(),
                got: format!("shape {shape:?}"),
            });
        }
        if voxel_um.iter().any(|v| !v.is_finite() || *v <= 0.0) {
            return Err(OctError::Value {
                name: "voxel_um",
                reason: format!("expected three finite positive sizes in µm, got {voxel_um:?}"),
            });
        }
        let last = (0..3).try_fold(0usize, |acc, d| {
            (shape[d] - 1)
                .checked_mul(strides[d])
                .and_then(|s| acc.checked_add(s))
        });
        let n: usize = shape.iter().product();
        let ok = matches!(last, Some(l) if l < data.len())
            && data.len() >= n
            && no_alias(shape, strides);
        if !ok {
            return Err(OctError::Shape {
                name: "volume",
                expected: format!("a buffer laid out as shape {shape:?} with strides {strides:?}"),
                got: format!("{} samples", data.len()),
            });
        }
        Ok(Self {
            data,
            shape,
            strides,
            voxel_um,
        })
    }

    /// Wraps a C-ordered (x, y, z) buffer of any sample type (z fastest).
    pub fn c_order_of(data: Samples<'a>, shape: [usize; 3], voxel_um: [f64; 3]) -> Result<Self> {
        Self::of(data, shape, [shape[1] * shape[2], shape[2], 1], voxel_um)
    }

    /// Wraps a C-ordered (x, y, z) buffer (z fastest): the fast path.
    pub fn c_order(data: &'a [f32], shape: [usize; 3], voxel_um: [f64; 3]) -> Result<Self> {
        Self::new(data, shape, [shape[1] * shape[2], shape[2], 1], voxel_um)
    }

    /// Shape (nx, ny, nz).
    pub fn shape(&self) -> [usize; 3] {
        self.shape
    }

    /// Voxel size (dx, dy, dz) in µm.
    pub fn voxel_um(&self) -> [f64; 3] {
        self.voxel_um
    }

    /// Number of A-scans, nx * ny.
    pub fn n_ascans(&self) -> usize {
        self.shape[0] * self.shape[1]
    }

    /// The A-scan at lateral index (i, j): the samples along z, top (k = 0) first.
    ///
    /// Contiguous `f32` memory is borrowed; strided or integer memory is gathered (and
    /// converted) into `scratch`.
    #[inline]
    pub fn ascan<'s>(&'s self, i: usize, j: usize, scratch: &'s mut Vec<f32>) -> &'s [f32] {
        let base = i * self.strides[0] + j * self.strides[1];
        let nz = self.shape[2];
        let sz = self.strides[2];
        match self.data {
            Samples::F32(d) if sz == 1 => &d[base..base + nz],
            Samples::U8(d) if sz == 1 => {
                scratch.clear();
                scratch.extend(d[base..base + nz].iter().map(|&v| f32::from(v)));
                scratch
            }
            Samples::U16(d) if sz == 1 => {
                scratch.clear();
                scratch.extend(d[base..base + nz].iter().map(|&v| f32::from(v)));
                scratch
            }
            data => {
                scratch.clear();
                scratch.extend((0..nz).map(|k| data.get(base + k * sz)));
                scratch
            }
        }
    }

    /// The A-scan at lateral index (i, j) in its own sample type, when it is one contiguous
    /// run of memory (`None` otherwise: read it with [`VolumeView::ascan`]).
    #[inline]
    pub fn raw_ascan(&self, i: usize, j: usize) -> Option<Samples<'a>> {
        if self.strides[2] != 1 {
            return None;
        }
        let base = i * self.strides[0] + j * self.strides[1];
        let nz = self.shape[2];
        Some(match self.data {
            Samples::F32(d) => Samples::F32(&d[base..base + nz]),
            Samples::U8(d) => Samples::U8(&d[base..base + nz]),
            Samples::U16(d) => Samples::U16(&d[base..base + nz]),
        })
    }

    /// Whether the samples are floats (which may hold NaN or infinities).
    pub fn is_float(&self) -> bool {
        matches!(self.data, Samples::F32(_))
    }

    /// The lateral axis (0 = x, 1 = y) along which neighbouring A-scans are closest in memory.
    pub fn fast_lateral_axis(&self) -> usize {
        usize::from(self.strides[1] < self.strides[0])
    }

    /// Whether each A-scan is one contiguous run of memory (the fast path).
    pub fn z_contiguous(&self) -> bool {
        self.strides[2] == 1 || self.shape[2] == 1
    }

    /// Gathers `len` A-scans that are neighbours along the fast lateral axis, starting at
    /// lateral index (i, j), into `out` (A-scan after A-scan, `len * nz` samples). Reading
    /// them together turns an x-fastest layout's strided A-scans into contiguous row reads.
    pub fn gather_tile(&self, i: usize, j: usize, len: usize, out: &mut Vec<f32>) {
        let f = self.fast_lateral_axis();
        let (sf, sz, nz) = (self.strides[f], self.strides[2], self.shape[2]);
        let base = i * self.strides[0] + j * self.strides[1];
        out.clear();
        out.resize(len * nz, 0.0);
        for k in 0..nz {
            let row = base + k * sz;
            for m in 0..len {
                out[m * nz + k] = self.data.get(row + m * sf);
            }
        }
    }

    /// Whether any sample is NaN or +inf (-inf is valid: no signal). Integers never are.
    pub fn has_invalid(&self) -> bool {
        let Samples::F32(data) = self.data else {
            return false;
        };
        let bad = |v: &f32| v.is_nan() || *v == f32::INFINITY;
        let n: usize = self.shape.iter().product();
        if data.len() == n {
            return data.iter().any(bad);
        }
        let mut scratch = Vec::new();
        (0..self.shape[0])
            .any(|i| (0..self.shape[1]).any(|j| self.ascan(i, j, &mut scratch).iter().any(bad)))
    }

    /// Whether every sample is finite (one pass over the buffer when it is exactly the volume).
    pub fn all_finite(&self) -> bool {
        let Samples::F32(data) = self.data else {
            return true;
        };
        let n: usize = self.shape.iter().product();
        if data.len() == n {
            return data.iter().all(|v| v.is_finite());
        }
        let mut scratch = Vec::new();
        (0..self.shape[0]).all(|i| {
            (0..self.shape[1]).all(|j| self.ascan(i, j, &mut scratch).iter().all(|v| v.is_finite()))
        })
    }
}

/// True when the axes address distinct memory: sorting axes by stride, each stride must step
/// over the whole extent of the faster axes (a permutation of a dense array satisfies this).
fn no_alias(shape: [usize; 3], strides: [usize; 3]) -> bool {
    let mut order = [0usize, 1, 2];
    order.sort_by_key(|&d| strides[d]);
    let mut extent = 1usize;
    for &d in &order {
        if shape[d] > 1 && strides[d] < extent {
            return false;
        }
        extent = strides[d].saturating_mul(shape[d]).max(extent);
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    const VOX: [f64; 3] = [8.0, 9.0, 4.0];

    /// Sample (i, j, k) of a 3 x 4 x 5 volume: 100 i + 10 j + k.
    fn value(i: usize, j: usize, k: usize) -> f32 {
        (100 * i + 10 * j + k) as f32
    }

    /// The 3 x 4 x 5 volume laid out with `strides`, in a buffer of `len` samples (the rest
    /// NaN).
    fn laid_out(strides: [usize; 3], len: usize) -> Vec<f32> {
        let mut v = vec![f32::NAN; len];
        for i in 0..3 {
            for j in 0..4 {
                for k in 0..5 {
                    v[i * strides[0] + j * strides[1] + k * strides[2]] = value(i, j, k);
                }
            }
        }
        v
    }

    fn column(i: usize, j: usize) -> Vec<f32> {
        (0..5).map(|k| value(i, j, k)).collect()
    }

    #[test]
    fn every_layout_reads_the_same_ascans() {
        // C order, x fastest (Fortran), y fastest, and C order padded between A-scans
        for strides in [[20, 5, 1], [1, 3, 12], [4, 1, 12], [28, 7, 1]] {
            let len = 2 * strides[0] + 3 * strides[1] + 4 * strides[2] + 1;
            let v = laid_out(strides, len);
            let view = VolumeView::new(&v, [3, 4, 5], strides, VOX).unwrap();
            assert_eq!(
                (view.shape(), view.voxel_um(), view.n_ascans()),
                ([3, 4, 5], VOX, 12)
            );
            let mut scratch = Vec::new();
            for i in 0..3 {
                for j in 0..4 {
                    assert_eq!(
                        view.ascan(i, j, &mut scratch),
                        &column(i, j)[..],
                        "{strides:?} ({i}, {j})"
                    );
                    match view.raw_ascan(i, j) {
                        Some(Samples::F32(c)) => assert!(strides[2] == 1 && c == &column(i, j)[..]),
                        None => assert_ne!(strides[2], 1),
                        Some(_) => panic!("not f32"),
                    }
                }
            }
            assert_eq!(view.z_contiguous(), strides[2] == 1);
            assert_eq!(
                view.fast_lateral_axis(),
                usize::from(strides[1] < strides[0])
            );
            assert!(
                view.is_float() && view.all_finite() && !view.has_invalid(),
                "{strides:?}"
            );
        }
    }

    #[test]
    fn a_tile_gathers_neighbours_along_the_fast_axis() {
        // x fastest: the tile runs along x
        let v = laid_out([1, 3, 12], 60);
        let view = VolumeView::new(&v, [3, 4, 5], [1, 3, 12], VOX).unwrap();
        let mut out = vec![7.0; 3];
        view.gather_tile(1, 2, 2, &mut out);
        assert_eq!(out, [column(1, 2), column(2, 2)].concat());
        // C order: along y
        let v = laid_out([20, 5, 1], 60);
        let view = VolumeView::new(&v, [3, 4, 5], [20, 5, 1], VOX).unwrap();
        view.gather_tile(2, 1, 3, &mut out);
        assert_eq!(out, [column(2, 1), column(2, 2), column(2, 3)].concat());
    }

    #[test]
    fn integer_samples_read_as_floats() {
        let v8: Vec<u8> = (0..60).map(|x| x as u8).collect();
        let v16: Vec<u16> = (0..60).map(|x| 1000 + x as u16).collect();
        let mut scratch = Vec::new();
        let a = VolumeView::c_order_of(Samples::U8(&v8), [3, 4, 5], VOX).unwrap();
        assert_eq!(a.ascan(2, 1, &mut scratch), &[45.0, 46.0, 47.0, 48.0, 49.0]);
        assert!(matches!(a.raw_ascan(2, 1), Some(Samples::U8(c)) if c == &v8[45..50]));
        let b = VolumeView::c_order_of(Samples::U16(&v16), [3, 4, 5], VOX).unwrap();
        assert_eq!(
            b.ascan(0, 3, &mut scratch),
            &[1015.0, 1016.0, 1017.0, 1018.0, 1019.0]
        );
        assert!(matches!(b.raw_ascan(0, 3), Some(Samples::U16(c)) if c == &v16[15..20]));
        // integers strided: gathered and converted
        let c = VolumeView::of(Samples::U16(&v16), [3, 4, 5], [1, 3, 12], VOX).unwrap();
        assert_eq!(
            c.ascan(1, 1, &mut scratch),
            &[1004.0, 1016.0, 1028.0, 1040.0, 1052.0]
        );
        let mut out = Vec::new();
        c.gather_tile(0, 0, 2, &mut out);
        assert_eq!(&out[5..], &[1001.0, 1013.0, 1025.0, 1037.0, 1049.0]);
        let d = VolumeView::of(Samples::U8(&v8), [3, 4, 5], [1, 3, 12], VOX).unwrap();
        assert_eq!(d.ascan(1, 1, &mut scratch), &[4.0, 16.0, 28.0, 40.0, 52.0]);
        for v in [a, b, c, d] {
            assert!(!v.is_float() && v.all_finite() && !v.has_invalid());
        }
    }

    #[test]
    fn nan_and_plus_infinity_are_invalid_and_minus_infinity_is_not() {
        for (bad, invalid) in [
            (f32::NAN, true),
            (f32::INFINITY, true),
            (f32::NEG_INFINITY, false),
        ] {
            // the buffer exactly the volume, and a padded buffer whose padding is NaN
            for strides in [[20, 5, 1], [28, 7, 1]] {
                let len = 2 * strides[0] + 3 * strides[1] + 5;
                let mut v = laid_out(strides, len);
                if len == 60 {
                    assert!(!VolumeView::new(&v, [3, 4, 5], strides, VOX)
                        .unwrap()
                        .has_invalid());
                }
                v[strides[0] + 2 * strides[1] + 3] = bad;
                let view = VolumeView::new(&v, [3, 4, 5], strides, VOX).unwrap();
                assert_eq!(view.has_invalid(), invalid, "{bad} {strides:?}");
                assert!(!view.all_finite(), "{bad} {strides:?}");
            }
        }
        // the padding alone is never read
        let v = laid_out([28, 7, 1], 2 * 28 + 3 * 7 + 5);
        let view = VolumeView::new(&v, [3, 4, 5], [28, 7, 1], VOX).unwrap();
        assert!(!view.has_invalid() && view.all_finite());
    }

    #[test]
    fn a_view_needs_sizes_voxels_and_a_buffer_that_hold_its_shape() {
        let v = vec![0.0f32; 60];
        for shape in [[0, 4, 5], [3, 0, 5], [3, 4, 0]] {
            let err = VolumeView::c_order(&v, shape, VOX).unwrap_err();
            assert!(
                matches!(err, OctError::Shape { name: "volume", .. }),
                "{err}"
            );
        }
        for vox in [
            [0.0, 9.0, 4.0],
            [8.0, f64::NAN, 4.0],
            [8.0, 9.0, f64::INFINITY],
            [8.0, 9.0, -4.0],
        ] {
            let err = VolumeView::c_order(&v, [3, 4, 5], vox).unwrap_err();
            assert!(
                matches!(
                    err,
                    OctError::Value {
                        name: "voxel_um",
                        ..
                    }
                ),
                "{err}"
            );
        }
        assert!(VolumeView::c_order(&v, [3, 4, 5], VOX).is_ok());
        assert!(VolumeView::c_order(&v[..59], [3, 4, 5], VOX).is_err());
        // strides whose last sample is the buffer's last, and one past it
        assert!(VolumeView::new(&v, [3, 4, 5], [1, 3, 12], VOX).is_ok());
        let err = VolumeView::new(&v, [3, 4, 5], [1, 3, 13], VOX).unwrap_err();
        assert!(err.to_string().contains("60 samples"), "{err}");
        // strides that overflow are refused, not wrapped
        assert!(VolumeView::new(&v, [3, 4, 5], [usize::MAX, 3, 12], VOX).is_err());
        assert!(VolumeView::new(&v, [3, 4, 5], [usize::MAX / 2, usize::MAX / 2, 1], VOX).is_err());
    }

    #[test]
    fn axes_alias_when_a_stride_falls_short_of_the_faster_axes_extent() {
        assert!(no_alias([3, 4, 5], [20, 5, 1]));
        assert!(no_alias([3, 4, 5], [1, 3, 12]));
        assert!(!no_alias([3, 4, 5], [20, 4, 1]));
        assert!(!no_alias([3, 4, 5], [1, 3, 11]));
        assert!(!no_alias([3, 4, 5], [5, 5, 1]));
        // an axis of one sample may have any stride
        assert!(no_alias([3, 1, 5], [5, 0, 1]));
        assert!(no_alias([1, 4, 5], [0, 5, 1]));
        // a single A-scan deep: z contiguous whatever its stride
        let v = vec![1.0f32; 12];
        let view = VolumeView::new(&v, [3, 4, 1], [4, 1, 7], VOX).unwrap();
        assert!(view.z_contiguous() && view.fast_lateral_axis() == 1);
    }
}
