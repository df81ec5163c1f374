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
