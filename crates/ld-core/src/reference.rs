//! The blurred reference image strokes are sampled from, and its gradient field.

/// Float RGB image with its luminance gradient.
#[derive(Debug, Clone)]
pub struct Reference {
    pub width_px: usize,
    pub height_px: usize,
    /// Blurred RGB, 3 floats a pixel.
    pub rgb: Vec<f32>,
    /// Sobel gradient of the blurred luminance.
    pub grad_x: Vec<f32>,
    pub grad_y: Vec<f32>,
    /// The same gradient at a coarse scale (4× the blur), for directions in flat areas.
    pub coarse_x: Vec<f32>,
    pub coarse_y: Vec<f32>,
}

impl Reference {
    /// Blurs `image` (RGB bytes) with a Gaussian of `sigma_px` and takes the Sobel gradient of
    /// its luminance, itself blurred by `gradient_sigma_px` so that stroke directions are smooth.
    pub fn new(
        image: &[u8],
        width_px: usize,
        height_px: usize,
        sigma_px: f32,
        gradient_sigma_px: f32,
    ) -> Self {
        let (w, h) = (width_px, height_px);
        let mut channels: Vec<Vec<f32>> = (0..3)
            .map(|c| {
                image
                    .iter()
                    .skip(c)
                    .step_by(3)
                    .map(|&v| f32::from(v))
                    .collect()
            })
            .collect();
        for ch in &mut channels {
            gaussian_blur(ch, w, h, sigma_px);
        }
        let mut rgb = vec![0f32; w * h * 3];
        for i in 0..w * h {
            for c in 0..3 {
                rgb[i * 3 + c] = channels[c][i];
            }
        }
        let mut lum: Vec<f32> = (0..w * h)
            .map(|i| 0.299 * channels[0][i] + 0.587 * channels[1][i] + 0.114 * channels[2][i])
            .collect();
        gaussian_blur(&mut lum, w, h, gradient_sigma_px);
        let (grad_x, grad_y) = sobel(&lum, w, h);
        // Blurring the already-blurred luminance by sqrt(15)·σ gives 4σ in all.
        gaussian_blur(&mut lum, w, h, gradient_sigma_px.max(1.0) * 15f32.sqrt());
        let (coarse_x, coarse_y) = sobel(&lum, w, h);
        Self {
            width_px: w,
            height_px: h,
            rgb,
            grad_x,
            grad_y,
            coarse_x,
            coarse_y,
        }
    }

    /// Reference colour at pixel (x, y).
    pub fn at(&self, x: usize, y: usize) -> [f32; 3] {
        let i = (y * self.width_px + x) * 3;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// Gradient at pixel (x, y).
    pub fn gradient(&self, x: usize, y: usize) -> (f32, f32) {
        let i = y * self.width_px + x;
        (self.grad_x[i], self.grad_y[i])
    }

    /// Coarse-scale gradient at pixel (x, y).
    pub fn coarse_gradient(&self, x: usize, y: usize) -> (f32, f32) {
        let i = y * self.width_px + x;
        (self.coarse_x[i], self.coarse_y[i])
    }
}

/// In-place separable Gaussian blur with clamped edges.
pub fn gaussian_blur(data: &mut [f32], w: usize, h: usize, sigma: f32) {
    if sigma <= 0.0 || w == 0 || h == 0 {
        return;
    }
    let radius = (3.0 * sigma).ceil() as isize;
    let mut kernel: Vec<f32> = (-radius..=radius)
        .map(|i| (-((i * i) as f32) / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f32 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= sum);
    let mut tmp = vec![0f32; data.len()];
    let r = radius as usize;
    // Horizontal: clamped reads only near the edges; the same sums, in the same order, inside.
    for y in 0..h {
        let row = &data[y * w..(y + 1) * w];
        let out = &mut tmp[y * w..(y + 1) * w];
        for (x, o) in out.iter_mut().enumerate() {
            let mut acc = 0.0;
            if x >= r && x + r < w {
                for (kv, v) in kernel.iter().zip(&row[x - r..=x + r]) {
                    acc += kv * v;
                }
            } else {
                for (k, kv) in kernel.iter().enumerate() {
                    let xx = (x as isize + k as isize - radius).clamp(0, w as isize - 1) as usize;
                    acc += kv * row[xx];
                }
            }
            *o = acc;
        }
    }
    // Vertical: whole rows at a time (cache-friendly), each pixel summed in kernel order.
    let mut acc = vec![0f32; w];
    for y in 0..h {
        acc.iter_mut().for_each(|a| *a = 0.0);
        for (k, kv) in kernel.iter().enumerate() {
            let yy = (y as isize + k as isize - radius).clamp(0, h as isize - 1) as usize;
            for (a, v) in acc.iter_mut().zip(&tmp[yy * w..(yy + 1) * w]) {
                *a += kv * v;
            }
        }
        data[y * w..(y + 1) * w].copy_from_slice(&acc);
    }
}

/// Sobel derivatives with clamped edges.
fn sobel(v: &[f32], w: usize, h: usize) -> (Vec<f32>, Vec<f32>) {
    let mut gx = vec![0f32; w * h];
    let mut gy = vec![0f32; w * h];
    let at = |x: isize, y: isize| {
        v[y.clamp(0, h as isize - 1) as usize * w + x.clamp(0, w as isize - 1) as usize]
    };
    for y in 0..h as isize {
        for x in 0..w as isize {
            let i = y as usize * w + x as usize;
            gx[i] = (at(x + 1, y - 1) + 2.0 * at(x + 1, y) + at(x + 1, y + 1))
                - (at(x - 1, y - 1) + 2.0 * at(x - 1, y) + at(x - 1, y + 1));
            gy[i] = (at(x - 1, y + 1) + 2.0 * at(x, y + 1) + at(x + 1, y + 1))
                - (at(x - 1, y - 1) + 2.0 * at(x, y - 1) + at(x + 1, y - 1));
        }
    }
    (gx, gy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blur_keeps_constant_images_and_mean() {
        let mut v = vec![7.0f32; 20 * 10];
        gaussian_blur(&mut v, 20, 10, 2.0);
        assert!(v.iter().all(|x| (x - 7.0).abs() < 1e-4));
    }

    #[test]
    fn gradient_points_across_a_vertical_edge() {
        let (w, h) = (20, 10);
        let img: Vec<u8> = (0..w * h)
            .flat_map(|i| if i % w < 10 { [0u8; 3] } else { [255u8; 3] })
            .collect();
        let r = Reference::new(&img, w, h, 1.0, 1.0);
        let (gx, gy) = r.gradient(10, 5);
        assert!(gx > 10.0 && gy.abs() < 1e-3, "({gx}, {gy})");
    }
}
