//! [`Image`], the RGB frame a renderer produces, and the copy of OpenGL's
//! bottom-up pixel rows into it.

/// An RGB image, 8 bits per channel, rows from the top.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Image {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Image {
        Image {
            width,
            height,
            rgb: vec![0; width as usize * height as usize * 3],
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixels, `width * height * 3` bytes, row by row from the top.
    pub fn rgb(&self) -> &[u8] {
        &self.rgb
    }

    /// The pixels, writable (to draw panels or text into the frame).
    pub fn rgb_mut(&mut self) -> &mut [u8] {
        &mut self.rgb
    }

    /// The pixel at column `x`, row `y` (from the top), or `None` outside.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        Some([self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]])
    }

    /// The bytes, consuming the image.
    pub fn into_rgb(self) -> Vec<u8> {
        self.rgb
    }

    /// Fills the image (resized to `width x height` if need be) from
    /// `readback`, RGB rows as `mjr_readPixels` writes them.
    pub(super) fn copy_from_gl_rows(&mut self, width: u32, height: u32, readback: &[u8]) {
        // OpenGL's rows run from the bottom.
        if self.width != width || self.height != height {
            *self = Image::new(width, height);
        }
        let row = width as usize * 3;
        for (dst, src) in self
            .rgb
            .chunks_exact_mut(row)
            .zip(readback.chunks_exact(row).rev())
        {
            dst.copy_from_slice(src);
        }
    }
}
