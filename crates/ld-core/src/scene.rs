//! `scene.npz` version 1 (contract 1, see ARCHITECTURE.md): its keys, the checks of every
//! rule, reading and writing.
//!
//! The perception sidecar writes this archive; a user may also write one by hand from their
//! own masks and depth. [`SCENE_KEYS`] is the contract's table; [`Scene::from_arrays`] checks
//! every rule of it, for the archive reader and for the Python bindings alike, and each
//! broken rule is an error that names the key and the rule.

use std::collections::{HashMap, HashSet};
use std::fs::File;
use std::io::{BufReader, Read, Seek};
use std::path::Path;

use ndarray::{ArrayD, IxDyn};
use ndarray_npy::npy::header::Header;
use ndarray_npy::{NpzWriter, ReadNpyError, ReadNpyExt, ReadableElement, WritableElement};

use crate::error::{CoreError, Result};
use crate::limits::{Limits, MAX_NPY_HEADER_BYTES, element_count};

/// The contract version this module reads and writes.
pub const SCENE_VERSION: i32 = 1;

/// One dimension of a contract-1 array.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dim {
    /// The image height H (>= 1), shared by every (H,W) array.
    Height,
    /// The image width W (>= 1).
    Width,
    /// The number of segments S, shared by the `segment_*` arrays.
    Segments,
    /// The length B of `meta_json` in bytes.
    Bytes,
    /// A fixed length (the 3 channels of `image`).
    Fixed(usize),
}

impl Dim {
    /// The dimension as the contract's table writes it: `H`, `W`, `S`, `B` or a number.
    pub fn symbol(self) -> String {
        match self {
            Dim::Height => "H".into(),
            Dim::Width => "W".into(),
            Dim::Segments => "S".into(),
            Dim::Bytes => "B".into(),
            Dim::Fixed(n) => n.to_string(),
        }
    }
}

/// One key of contract 1: its name, NumPy dtype and shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SceneKey {
    pub name: &'static str,
    /// The NumPy dtype name (`int32`, `uint8`, `float32`).
    pub dtype: &'static str,
    pub shape: &'static [Dim],
}

impl SceneKey {
    pub const VERSION: SceneKey = key("version", "int32", &[]);
    pub const IMAGE: SceneKey = key("image", "uint8", &[Dim::Height, Dim::Width, Dim::Fixed(3)]);
    pub const DEPTH: SceneKey = key("depth", "float32", &[Dim::Height, Dim::Width]);
    pub const PANOPTIC: SceneKey = key("panoptic", "int32", &[Dim::Height, Dim::Width]);
    pub const SEGMENT_ID: SceneKey = key("segment_id", "int32", &[Dim::Segments]);
    pub const SEGMENT_ISTHING: SceneKey = key("segment_isthing", "uint8", &[Dim::Segments]);
    pub const SEGMENT_CATEGORY: SceneKey = key("segment_category", "int32", &[Dim::Segments]);
    pub const SEGMENT_SCORE: SceneKey = key("segment_score", "float32", &[Dim::Segments]);
    pub const META_JSON: SceneKey = key("meta_json", "uint8", &[Dim::Bytes]);

    /// The shape as the contract's table writes it: `()`, `(H,W,3)`, `(S,)`.
    pub fn shape_text(&self) -> String {
        tuple_text(self.shape.iter().map(|d| d.symbol()))
    }
}

const fn key(name: &'static str, dtype: &'static str, shape: &'static [Dim]) -> SceneKey {
    SceneKey { name, dtype, shape }
}

/// The keys of contract 1, in the order the table lists them (and the order they are checked).
pub const SCENE_KEYS: [SceneKey; 9] = [
    SceneKey::VERSION,
    SceneKey::IMAGE,
    SceneKey::DEPTH,
    SceneKey::PANOPTIC,
    SceneKey::SEGMENT_ID,
    SceneKey::SEGMENT_ISTHING,
    SceneKey::SEGMENT_CATEGORY,
    SceneKey::SEGMENT_SCORE,
    SceneKey::META_JSON,
];

/// `(a,b)`, `(a,)` or `()`, as Python writes a tuple.
fn tuple_text(items: impl IntoIterator<Item = String>) -> String {
    let items: Vec<String> = items.into_iter().collect();
    match items.as_slice() {
        [one] => format!("({one},)"),
        _ => format!("({})", items.join(",")),
    }
}

/// One array as an archive or a caller holds it, before any check: its shape and its
/// elements in row-major (C) order.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyArray<T> {
    pub shape: Vec<usize>,
    pub data: Vec<T>,
}

impl<T> KeyArray<T> {
    /// A 0-dimensional array (shape `()`).
    pub fn scalar(value: T) -> Self {
        Self {
            shape: Vec::new(),
            data: vec![value],
        }
    }

    /// A 1-dimensional array.
    pub fn vector(data: Vec<T>) -> Self {
        Self {
            shape: vec![data.len()],
            data,
        }
    }
}

/// The `meta_json` of a scene: the archive's bytes, or JSON a caller already holds.
#[derive(Debug, Clone, PartialEq)]
pub enum MetaJson {
    /// The uint8 (B,) array of UTF-8 JSON text, as the archive stores it.
    Bytes(KeyArray<u8>),
    /// Parsed JSON.
    Value(serde_json::Value),
}

/// The arrays of a scene by contract-1 key, unchecked: what [`Scene::from_arrays`] takes.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneArrays {
    pub version: KeyArray<i32>,
    pub image: KeyArray<u8>,
    pub depth: KeyArray<f32>,
    pub panoptic: KeyArray<i32>,
    pub segment_id: KeyArray<i32>,
    pub segment_isthing: KeyArray<u8>,
    /// `None` (a caller without categories; an archive must have the key): every segment
    /// gets [`Segment::NO_CATEGORY`].
    pub segment_category: Option<KeyArray<i32>>,
    /// `None` (a caller without scores; an archive must have the key): every segment gets
    /// [`Segment::NO_SCORE`].
    pub segment_score: Option<KeyArray<f32>>,
    pub meta_json: MetaJson,
}

/// The sizes the keys checked so far have fixed (H, W, S, B), with the key that fixed each.
#[derive(Debug, Default)]
struct BoundDims {
    bound: Vec<(Dim, usize, &'static str)>,
}

impl BoundDims {
    fn get(&self, dim: Dim) -> Option<(usize, &'static str)> {
        self.bound
            .iter()
            .find(|(d, _, _)| *d == dim)
            .map(|&(_, n, by)| (n, by))
    }

    /// Checks `array` against the shape of `key`, fixing the sizes it is the first to use.
    fn check<T>(&mut self, key: &SceneKey, array: &KeyArray<T>) -> Result<()> {
        let got = array.shape.as_slice();
        let len: usize = got.iter().product();
        if array.data.len() != len {
            return Err(CoreError::invalid(
                key.name,
                format!(
                    "holds {} values, not the {len} of its shape {got:?}",
                    array.data.len()
                ),
            ));
        }
        let known: Vec<Option<(usize, &str)>> = key.shape.iter().map(|&d| self.get(d)).collect();
        let fits = got.len() == key.shape.len()
            && key
                .shape
                .iter()
                .zip(got)
                .zip(&known)
                .all(|((d, &n), k)| match (d, k) {
                    (Dim::Fixed(want), _) => n == *want,
                    (_, Some((want, _))) => n == *want,
                    (_, None) => true,
                });
        if !fits {
            return Err(CoreError::invalid(key.name, shape_rule(key, &known, got)));
        }
        let image_side = |d: &Dim| matches!(d, Dim::Height | Dim::Width);
        if key
            .shape
            .iter()
            .zip(got)
            .any(|(d, &n)| image_side(d) && n == 0)
        {
            return Err(CoreError::invalid(
                key.name,
                format!(
                    "must have shape {} with H,W >= 1, got {got:?}",
                    key.shape_text()
                ),
            ));
        }
        for ((&dim, &n), k) in key.shape.iter().zip(got).zip(&known) {
            if k.is_none() && !matches!(dim, Dim::Fixed(_)) {
                self.bound.push((dim, n, key.name));
            }
        }
        Ok(())
    }
}

/// The rule a wrong shape breaks: the shape, with the sizes earlier keys fixed.
fn shape_rule(key: &SceneKey, known: &[Option<(usize, &str)>], got: &[usize]) -> String {
    if key.shape.is_empty() {
        return format!("must be a scalar (shape ()), got shape {got:?}");
    }
    let like = known.iter().flatten().map(|&(_, by)| by).next();
    match like {
        Some(by) if known.iter().all(Option::is_some) => {
            let sizes = tuple_text(known.iter().flatten().map(|(n, _)| n.to_string()));
            format!(
                "must have shape {} = {sizes} like {by}, got {got:?}",
                key.shape_text()
            )
        }
        _ => format!("must have shape {}, got {got:?}", key.shape_text()),
    }
}

/// One listed segment of the panoptic map.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Id used in the panoptic map (> 0).
    pub id: i32,
    /// `true` for a thing (object instance), `false` for stuff.
    pub is_thing: bool,
    /// COCO-panoptic category id, or -1 if the backend has none.
    pub category: i32,
    /// Confidence in [0, 1].
    pub score: f32,
}

impl Segment {
    /// The category of a segment whose backend has none.
    pub const NO_CATEGORY: i32 = -1;
    /// The score of a segment whose backend gives none.
    pub const NO_SCORE: f32 = 1.0;
}

/// A validated scene: photo, depth, panoptic segmentation.
///
/// Pixel arrays are row-major, `width_px * height_px` long (`image` three times that).
#[derive(Debug, Clone)]
pub struct Scene {
    pub width_px: usize,
    pub height_px: usize,
    /// RGB, row-major, 3 bytes a pixel.
    pub image: Vec<u8>,
    /// Relative depth, 1 = nearest, 0 = farthest.
    pub depth: Vec<f32>,
    /// Segment id of each pixel.
    pub panoptic: Vec<i32>,
    pub segments: Vec<Segment>,
    /// The archive's `meta_json`, parsed.
    pub meta: serde_json::Value,
}

impl Scene {
    /// Builds a scene from its parts and checks every rule of contract 1.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        width_px: usize,
        height_px: usize,
        image: Vec<u8>,
        depth: Vec<f32>,
        panoptic: Vec<i32>,
        segments: Vec<Segment>,
        meta: serde_json::Value,
    ) -> Result<Self> {
        let scene = Self {
            width_px,
            height_px,
            image,
            depth,
            panoptic,
            segments,
            meta,
        };
        scene.validate()?;
        Ok(scene)
    }

    /// Number of pixels.
    pub fn pixel_count(&self) -> usize {
        self.width_px * self.height_px
    }

    /// The segment ids of the things (object instances).
    pub fn thing_ids(&self) -> HashSet<i32> {
        self.segments
            .iter()
            .filter(|s| s.is_thing)
            .map(|s| s.id)
            .collect()
    }

    /// Checks every rule of contract 1 that the types do not already guarantee.
    pub fn validate(&self) -> Result<()> {
        let (w, h) = (self.width_px, self.height_px);
        if w == 0 || h == 0 {
            return Err(CoreError::invalid(
                SceneKey::IMAGE.name,
                format!("must be (H,W,3) with H,W >= 1, got ({h},{w},3)"),
            ));
        }
        let n = w * h;
        if self.image.len() != n * 3 {
            return Err(CoreError::invalid(
                SceneKey::IMAGE.name,
                format!(
                    "must hold H*W*3 = {} bytes, got {}",
                    n * 3,
                    self.image.len()
                ),
            ));
        }
        if self.depth.len() != n {
            return Err(CoreError::invalid(
                SceneKey::DEPTH.name,
                format!("must be (H,W) = ({h},{w}) like image"),
            ));
        }
        if self.panoptic.len() != n {
            return Err(CoreError::invalid(
                SceneKey::PANOPTIC.name,
                format!("must be (H,W) = ({h},{w}) like image"),
            ));
        }
        if let Some(i) = self.depth.iter().position(|d| !d.is_finite()) {
            return Err(CoreError::invalid(
                SceneKey::DEPTH.name,
                format!(
                    "must be finite everywhere; pixel (row {}, col {}) is {}",
                    i / w,
                    i % w,
                    self.depth[i]
                ),
            ));
        }
        if let Some(i) = self.depth.iter().position(|d| !(0.0..=1.0).contains(d)) {
            return Err(CoreError::invalid(
                SceneKey::DEPTH.name,
                format!(
                    "must be normalised to [0,1] (1 = nearest); pixel (row {}, col {}) is {}",
                    i / w,
                    i % w,
                    self.depth[i]
                ),
            ));
        }
        if self.segments.is_empty() {
            return Err(CoreError::invalid(
                SceneKey::SEGMENT_ID.name,
                "must list at least one segment",
            ));
        }
        let mut seen = HashSet::with_capacity(self.segments.len());
        for s in &self.segments {
            if s.id <= 0 {
                return Err(CoreError::invalid(
                    SceneKey::SEGMENT_ID.name,
                    format!("ids must be > 0, found {}", s.id),
                ));
            }
            if !seen.insert(s.id) {
                return Err(CoreError::invalid(
                    SceneKey::SEGMENT_ID.name,
                    format!("ids must be unique, {} appears twice", s.id),
                ));
            }
            if s.category < Segment::NO_CATEGORY {
                return Err(CoreError::invalid(
                    SceneKey::SEGMENT_CATEGORY.name,
                    format!(
                        "must be a category id >= 0 or -1, found {} for segment {}",
                        s.category, s.id
                    ),
                ));
            }
            if !(s.score.is_finite() && (0.0..=1.0).contains(&s.score)) {
                return Err(CoreError::invalid(
                    SceneKey::SEGMENT_SCORE.name,
                    format!("must be in [0,1], found {} for segment {}", s.score, s.id),
                ));
            }
        }
        if let Some(i) = self.panoptic.iter().position(|p| !seen.contains(p)) {
            return Err(CoreError::invalid(
                SceneKey::PANOPTIC.name,
                format!(
                    "holds id {} at (row {}, col {}) that segment_id does not list",
                    self.panoptic[i],
                    i / w,
                    i % w
                ),
            ));
        }
        if !self.meta.is_object() {
            return Err(CoreError::invalid(
                SceneKey::META_JSON.name,
                "must be a JSON object",
            ));
        }
        Ok(())
    }

    /// Index of each segment id in `segments`.
    pub fn segment_index(&self) -> HashMap<i32, usize> {
        self.segments
            .iter()
            .enumerate()
            .map(|(i, s)| (s.id, i))
            .collect()
    }

    /// RGB of pixel (x, y).
    pub fn rgb(&self, x: usize, y: usize) -> [u8; 3] {
        let i = (y * self.width_px + x) * 3;
        [self.image[i], self.image[i + 1], self.image[i + 2]]
    }

    /// Builds a scene from its arrays by contract-1 key, checking every rule of the
    /// contract: the shapes of [`SCENE_KEYS`] (H and W fixed by `image`, S by `segment_id`),
    /// the version, `meta_json`, the 0/1 flags, then the rules of [`Scene::validate`]. The
    /// first broken rule is the error, naming its key.
    pub fn from_arrays(arrays: SceneArrays) -> Result<Self> {
        let SceneArrays {
            version,
            image,
            depth,
            panoptic,
            segment_id,
            segment_isthing,
            segment_category,
            segment_score,
            meta_json,
        } = arrays;
        let mut dims = BoundDims::default();
        dims.check(&SceneKey::VERSION, &version)?;
        let v = version.data.first().copied().unwrap_or_default();
        if v != SCENE_VERSION {
            return Err(CoreError::invalid(
                SceneKey::VERSION.name,
                format!("must be {SCENE_VERSION}, got {v}"),
            ));
        }
        dims.check(&SceneKey::IMAGE, &image)?;
        dims.check(&SceneKey::DEPTH, &depth)?;
        dims.check(&SceneKey::PANOPTIC, &panoptic)?;
        dims.check(&SceneKey::SEGMENT_ID, &segment_id)?;
        dims.check(&SceneKey::SEGMENT_ISTHING, &segment_isthing)?;
        let s = segment_id.data.len();
        let category =
            segment_category.unwrap_or_else(|| KeyArray::vector(vec![Segment::NO_CATEGORY; s]));
        dims.check(&SceneKey::SEGMENT_CATEGORY, &category)?;
        let score = segment_score.unwrap_or_else(|| KeyArray::vector(vec![Segment::NO_SCORE; s]));
        dims.check(&SceneKey::SEGMENT_SCORE, &score)?;
        let meta = match meta_json {
            MetaJson::Bytes(bytes) => {
                dims.check(&SceneKey::META_JSON, &bytes)?;
                parse_meta_json(bytes.data)?
            }
            MetaJson::Value(value) => value,
        };
        let columns = segment_id
            .data
            .iter()
            .zip(&segment_isthing.data)
            .zip(&category.data)
            .zip(&score.data);
        let mut segments = Vec::with_capacity(s);
        for (i, (((&id, &flag), &category), &score)) in columns.enumerate() {
            if flag > 1 {
                return Err(CoreError::invalid(
                    SceneKey::SEGMENT_ISTHING.name,
                    format!("must be 0 or 1, found {flag} at index {i}"),
                ));
            }
            segments.push(Segment {
                id,
                is_thing: flag == 1,
                category,
                score,
            });
        }
        let (h, w) = (image.shape[0], image.shape[1]);
        Self::new(w, h, image.data, depth.data, panoptic.data, segments, meta)
    }

    /// Reads and validates a `scene.npz` within the default [`Limits`].
    pub fn read_npz(path: &Path) -> Result<Self> {
        Self::read_npz_within(path, &Limits::default())
    }

    /// Reads and validates a `scene.npz`, checking each array's declared shape against
    /// `limits` before reading (and allocating) it.
    pub fn read_npz_within(path: &Path, limits: &Limits) -> Result<Self> {
        let unreadable = |reason: String| CoreError::SceneUnreadable {
            path: path.to_path_buf(),
            reason,
        };
        let file = File::open(path).map_err(|e| unreadable(e.to_string()))?;
        Self::read_npz_from(BufReader::new(file), limits).map_err(|e| match e {
            CoreError::SceneUnreadable { reason, .. } => unreadable(reason),
            other => other,
        })
    }

    /// Reads and validates a `scene.npz` from any seekable reader (bytes in memory, a file),
    /// within `limits`.
    pub fn read_npz_from<R: Read + Seek>(archive: R, limits: &Limits) -> Result<Self> {
        let zip = zip::ZipArchive::new(archive).map_err(|e| CoreError::SceneUnreadable {
            path: "scene.npz".into(),
            reason: format!("not an npz archive ({e})"),
        })?;
        let mut reader = KeyReader { zip, limits };
        Self::from_arrays(SceneArrays {
            version: reader.read(&SceneKey::VERSION)?,
            image: reader.read(&SceneKey::IMAGE)?,
            depth: reader.read(&SceneKey::DEPTH)?,
            panoptic: reader.read(&SceneKey::PANOPTIC)?,
            segment_id: reader.read(&SceneKey::SEGMENT_ID)?,
            segment_isthing: reader.read(&SceneKey::SEGMENT_ISTHING)?,
            segment_category: Some(reader.read(&SceneKey::SEGMENT_CATEGORY)?),
            segment_score: Some(reader.read(&SceneKey::SEGMENT_SCORE)?),
            meta_json: MetaJson::Bytes(reader.read(&SceneKey::META_JSON)?),
        })
    }

    /// Writes the scene as a `scene.npz` (contract 1), through a temporary file renamed into place.
    pub fn write_npz(&self, path: &Path) -> Result<()> {
        let (h, w, s) = (self.height_px, self.width_px, self.segments.len());
        let meta = serde_json::to_vec(&self.meta).map_err(|e| CoreError::write(path, e))?;
        crate::atomic::write_with(path, |file| {
            let mut npz = NpzWriter::new_compressed(file);
            npz.add_array(SceneKey::VERSION.name, &ndarray::arr0(SCENE_VERSION))
                .map_err(std::io::Error::other)?;
            put(
                &mut npz,
                SceneKey::IMAGE.name,
                &[h, w, 3],
                self.image.clone(),
            )?;
            put(&mut npz, SceneKey::DEPTH.name, &[h, w], self.depth.clone())?;
            put(
                &mut npz,
                SceneKey::PANOPTIC.name,
                &[h, w],
                self.panoptic.clone(),
            )?;
            put(
                &mut npz,
                SceneKey::SEGMENT_ID.name,
                &[s],
                self.segments.iter().map(|g| g.id).collect(),
            )?;
            put(
                &mut npz,
                SceneKey::SEGMENT_ISTHING.name,
                &[s],
                self.segments.iter().map(|g| u8::from(g.is_thing)).collect(),
            )?;
            put(
                &mut npz,
                SceneKey::SEGMENT_CATEGORY.name,
                &[s],
                self.segments.iter().map(|g| g.category).collect(),
            )?;
            put(
                &mut npz,
                SceneKey::SEGMENT_SCORE.name,
                &[s],
                self.segments.iter().map(|g| g.score).collect(),
            )?;
            put(
                &mut npz,
                SceneKey::META_JSON.name,
                &[meta.len()],
                meta.clone(),
            )?;
            npz.finish().map_err(std::io::Error::other)?;
            Ok(())
        })
    }
}

fn put<W: std::io::Write + Seek, T: WritableElement>(
    npz: &mut NpzWriter<W>,
    key: &str,
    dims: &[usize],
    data: Vec<T>,
) -> std::io::Result<()> {
    let array = ArrayD::from_shape_vec(IxDyn(dims), data).map_err(std::io::Error::other)?;
    npz.add_array(key, &array).map_err(std::io::Error::other)
}

/// The archive's `meta_json` bytes as JSON: UTF-8 text that parses.
fn parse_meta_json(bytes: Vec<u8>) -> Result<serde_json::Value> {
    let key = SceneKey::META_JSON.name;
    let text = String::from_utf8(bytes)
        .map_err(|e| CoreError::invalid(key, format!("must be UTF-8 ({e})")))?;
    serde_json::from_str(&text)
        .map_err(|e| CoreError::invalid(key, format!("must be valid JSON ({e})")))
}

struct KeyReader<'a, R: Read + Seek> {
    zip: zip::ZipArchive<R>,
    limits: &'a Limits,
}

impl<R: Read + Seek> KeyReader<'_, R> {
    /// The name `key` is stored under (`key` or `key.npy`).
    fn stored_name(&self, key: &SceneKey) -> Result<String> {
        let with_ext = format!("{}.npy", key.name);
        self.zip
            .file_names()
            .find(|n| *n == key.name || *n == with_ext)
            .map(str::to_owned)
            .ok_or(CoreError::SceneMissingKey { key: key.name })
    }

    /// The largest number of elements `key` may declare: the pixel budget for the (H,W)
    /// arrays (three values a pixel for `image`), the segment limit for the (S,) arrays, the
    /// text limit for `meta_json`.
    fn element_budget(&self, key: &SceneKey) -> (u64, String) {
        let l = self.limits;
        if key.shape.contains(&Dim::Height) {
            let per_pixel = if key.shape.len() == 3 { 3 } else { 1 };
            let budget = l.max_pixels.saturating_mul(per_pixel);
            let what = format!("the pixel budget of {} (raise --max-pixels)", l.max_pixels);
            (budget, what)
        } else if key.shape.contains(&Dim::Segments) {
            (
                l.max_segments,
                format!("the limit of {} segments", l.max_segments),
            )
        } else if key.shape.contains(&Dim::Bytes) {
            (
                l.max_text_bytes,
                format!("the limit of {} bytes", l.max_text_bytes),
            )
        } else {
            (1, "one value".to_string())
        }
    }

    /// The array of `key`, of the key's dtype, as it is stored; its declared shape is checked
    /// against the limits before any of its data is read.
    fn read<T: ReadableElement + Copy>(&mut self, key: &SceneKey) -> Result<KeyArray<T>> {
        let (name, dtype) = (key.name, key.dtype);
        let stored = self.stored_name(key)?;
        let unreadable = |e: &dyn std::fmt::Display| {
            CoreError::invalid(name, format!("cannot be read as {dtype} ({e})"))
        };
        let shape = {
            let entry = self.zip.by_name(&stored).map_err(|e| unreadable(&e))?;
            npy_shape(entry).map_err(|e| CoreError::invalid(name, e))?
        };
        let (budget, what) = self.element_budget(key);
        let count = element_count(&shape);
        if count.is_none_or(|n| n > budget) {
            let values = count.map_or_else(|| "more than 2^64".to_string(), |n| n.to_string());
            return Err(CoreError::invalid(
                name,
                format!("declares shape {shape:?} ({values} values), over {what}"),
            ));
        }
        let entry = self.zip.by_name(&stored).map_err(|e| unreadable(&e))?;
        let array = ArrayD::<T>::read_npy(entry).map_err(|e| match e {
            ReadNpyError::WrongDescriptor(found) => CoreError::invalid(
                name,
                format!("must have dtype {dtype}, found descriptor {found}"),
            ),
            other => unreadable(&other),
        })?;
        Ok(KeyArray {
            shape: array.shape().to_vec(),
            data: array.iter().copied().collect(),
        })
    }
}

/// The shape an `.npy` stream declares, read from a header of bounded length.
fn npy_shape(mut entry: impl Read) -> std::result::Result<Vec<usize>, String> {
    let mut lead = [0u8; 8];
    entry
        .read_exact(&mut lead)
        .map_err(|e| format!("is not an .npy array ({e})"))?;
    if &lead[..6] != b"\x93NUMPY" {
        return Err("is not an .npy array (no NUMPY magic)".into());
    }
    let len = match lead[6] {
        1 => {
            let mut b = [0u8; 2];
            entry.read_exact(&mut b).map_err(|e| e.to_string())?;
            u64::from(u16::from_le_bytes(b))
        }
        2 | 3 => {
            let mut b = [0u8; 4];
            entry.read_exact(&mut b).map_err(|e| e.to_string())?;
            u64::from(u32::from_le_bytes(b))
        }
        v => return Err(format!("is an .npy array of unknown format version {v}")),
    };
    if len > MAX_NPY_HEADER_BYTES {
        return Err(format!(
            "has an .npy header of {len} bytes, over the limit of {MAX_NPY_HEADER_BYTES}"
        ));
    }
    // Header::from_reader wants the whole stream from the magic on: replay what was read.
    let mut head = lead.to_vec();
    match lead[6] {
        1 => head.extend_from_slice(&(len as u16).to_le_bytes()),
        _ => head.extend_from_slice(&(len as u32).to_le_bytes()),
    }
    entry
        .take(len)
        .read_to_end(&mut head)
        .map_err(|e| e.to_string())?;
    let header = Header::from_reader(&mut head.as_slice())
        .map_err(|e| format!("has a broken .npy header ({e})"))?;
    Ok(header.shape)
}
