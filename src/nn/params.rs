//! Named parameter layout: every tensor of a network lives in one flat buffer.
//!
//! One flat buffer per role (weights, gradients, Adam moments, target weights) turns Adam and
//! the soft update into single fused, multi-threaded loops over ~25 M numbers for the 160×128
//! Rainbow net, while the names and shapes (PyTorch's `state_dict` keys, e.g. `conv1.weight`,
//! `value.0.weight_mu`) make checkpoints loadable by `torch.nn.Module.load_state_dict`.

use rand::Rng;

use crate::tensor::Real;

/// What a parameter is, for initialisation and statistics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamKind {
    /// A weight or bias drawn from `U(±bound)`.
    Uniform {
        /// The bound.
        bound: f64,
    },
    /// A noisy layer's σ, initialised to a constant.
    Sigma {
        /// The initial value σ0/√in.
        value: f64,
    },
}

/// One named tensor in the flat buffer.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamEntry {
    /// PyTorch-style `state_dict` key.
    pub name: String,
    /// Shape, PyTorch layout.
    pub shape: Vec<usize>,
    /// Start in the flat buffer.
    pub offset: usize,
    /// How it is initialised.
    pub kind: ParamKind,
}

impl ParamEntry {
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }
    /// Whether the tensor has no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The element range in the flat buffer.
    pub fn range(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.len()
    }
}

/// The ordered list of a network's tensors (in `state_dict` order).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParamLayout {
    /// The tensors, in order, contiguous.
    pub entries: Vec<ParamEntry>,
    /// Total number of elements.
    pub total: usize,
}

impl ParamLayout {
    /// Appends a tensor and returns its offset.
    pub fn push(&mut self, name: String, shape: Vec<usize>, kind: ParamKind) -> usize {
        let offset = self.total;
        let e = ParamEntry { name, shape, offset, kind };
        self.total += e.len();
        self.entries.push(e);
        offset
    }

    /// Draws initial values: `U(±bound)` tensors from `rng` in layout order, σ constants.
    pub fn init<T: Real>(&self, rng: &mut impl Rng, out: &mut [T]) {
        for e in &self.entries {
            let dst = &mut out[e.range()];
            match e.kind {
                ParamKind::Uniform { bound } => {
                    for v in dst {
                        *v = T::from_f64(rng.random_range(-bound..bound));
                    }
                }
                ParamKind::Sigma { value } => dst.fill(T::from_f64(value)),
            }
        }
    }

    /// The entry called `name`.
    pub fn get(&self, name: &str) -> Option<&ParamEntry> {
        self.entries.iter().find(|e| e.name == name)
    }
}
