//! `navrl export`: a trained agent's Q-network as an ONNX model, for a robot-side runtime.
//!
//! The graph is the network navrl evaluates with (docs/MODEL.md, docs/PYTORCH.md): the
//! Nature-DQN body, the goal features concatenated after the flatten, the dueling heads, and
//! for Rainbow the C51 softmax over atoms and its expectation. Noisy layers export their mean
//! weights μ, as greedy evaluation uses them. Inputs are `depth` `[batch, frame_stack, H, W]`
//! (the normalised stack the env feeds the agent) and, for navigation agents, `goal`
//! `[batch, 2]`; outputs are `q_values` `[batch, actions]` and, for Rainbow, `distribution`
//! `[batch, actions, atoms]` (probabilities). The model's metadata records what a robot-side
//! node needs to build the inputs (docs/ONNX.md). Opset 13, IR version 7.

// Each field is onnx.proto's field of the same name and number, documented there.
#[allow(missing_docs)]
pub mod proto;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use prost::Message;
use safetensors::SafeTensors;
use serde::Deserialize;

use crate::config::Config;
use crate::error::{Error, Result};
use proto::*;

/// ONNX operator set the graph is written against.
pub const OPSET: i64 = 13;
/// ONNX IR version matching [`OPSET`].
pub const IR_VERSION: i64 = 7;

/// The network of a learner checkpoint: `learner.json`'s `net`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct NetSpec {
    /// `d3qn` or `rainbow`.
    pub algo: String,
    /// Stacked frames.
    pub in_channels: usize,
    /// Image height, pixels.
    pub height: usize,
    /// Image width, pixels.
    pub width: usize,
    /// Goal features after the flatten (0 or 2).
    pub goal_features: usize,
    /// Discrete actions.
    pub actions: usize,
    /// Hidden units of each dueling stream.
    pub hidden: usize,
    /// C51 atoms (Rainbow).
    pub atoms: usize,
    /// Support minimum (Rainbow).
    pub v_min: f32,
    /// Support maximum (Rainbow).
    pub v_max: f32,
}

impl NetSpec {
    fn rainbow(&self) -> bool {
        self.algo == "rainbow"
    }

    /// Outputs per action of the heads: the atoms for Rainbow, 1 for D3QN.
    fn per_action(&self) -> usize {
        if self.rainbow() {
            self.atoms
        } else {
            1
        }
    }

    /// The C51 support as navrl's learner computes it (f64 linspace rounded to f32).
    pub fn support(&self) -> Vec<f32> {
        let (lo, hi, n) = (self.v_min as f64, self.v_max as f64, self.atoms);
        (0..n).map(|i| (lo + (hi - lo) * i as f64 / (n - 1) as f64) as f32).collect()
    }
}

#[derive(Deserialize)]
struct LearnerJson {
    net: NetSpec,
}

/// What [`export_onnx`] wrote.
#[derive(Debug, Clone)]
pub struct Exported {
    /// The checkpoint exported.
    pub checkpoint: PathBuf,
    /// Set when a corrupt `latest` was passed over for `previous`.
    pub warning: Option<String>,
    /// The network.
    pub net: NetSpec,
    /// The model's size, bytes.
    pub bytes: usize,
}

/// Writes the online network of the checkpoint at `target` (a run or checkpoint directory,
/// verified; or a checkpoint's `agent/learner` directory itself) as an ONNX model to `out`
/// (atomically).
pub fn export_onnx(target: &Path, out: &Path) -> Result<Exported> {
    let (checkpoint, warning, learner) = if target.join("learner.json").is_file() {
        let checkpoint = target.parent().and_then(Path::parent).map_or_else(|| target.to_path_buf(), Path::to_path_buf);
        (checkpoint, None, target.to_path_buf())
    } else {
        let (checkpoint, warning) = crate::checkpoint::find_verified_checkpoint(target)?;
        let learner = checkpoint.join("agent").join("learner");
        (checkpoint, warning, learner)
    };
    let json_path = learner.join("learner.json");
    let text = std::fs::read_to_string(&json_path).map_err(|e| Error::io("reading", &json_path, e))?;
    let net = serde_json::from_str::<LearnerJson>(&text)
        .map_err(|e| Error::Invalid { path: json_path.clone(), line: Some(e.line()), field: "net".into(), message: e.to_string() })?
        .net;
    if net.algo != "d3qn" && net.algo != "rainbow" {
        return Err(Error::Invalid {
            path: json_path,
            line: None,
            field: "net.algo".into(),
            message: format!("unknown algorithm `{}`", net.algo),
        });
    }
    let weights_path = learner.join("online.safetensors");
    let bytes = std::fs::read(&weights_path).map_err(|e| Error::io("reading", &weights_path, e))?;
    let tensors = read_tensors(&weights_path, &bytes)?;
    let run = crate::checkpoint::run_of_checkpoint(&checkpoint);
    let config = match &run {
        Some(r) if r.join("config.toml").exists() => Some(Config::load(&r.join("config.toml"))?),
        _ => None,
    };
    let model = build_model(&net, &tensors, config.as_ref(), &weights_path)?;
    let encoded = model.encode_to_vec();
    crate::fsutil::atomic_write(out, &encoded)?;
    Ok(Exported { checkpoint, warning, net, bytes: encoded.len() })
}

/// A checkpoint's F32 tensors by name: (shape, values).
type Tensors = HashMap<String, (Vec<usize>, Vec<f32>)>;

/// The F32 tensors of a safetensors file by name.
fn read_tensors(path: &Path, bytes: &[u8]) -> Result<Tensors> {
    let bad = |m: String| Error::Invalid { path: path.to_path_buf(), line: None, field: "tensors".into(), message: m };
    let st = SafeTensors::deserialize(bytes).map_err(|e| bad(e.to_string()))?;
    let mut out = HashMap::new();
    for (name, view) in st.tensors() {
        if view.dtype() != safetensors::Dtype::F32 {
            return Err(bad(format!("{name} is {:?}, expected F32", view.dtype())));
        }
        let data = view.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
        out.insert(name, (view.shape().to_vec(), data));
    }
    Ok(out)
}

/// Builds the graph as nodes and initializers.
struct Graph<'a> {
    nodes: Vec<NodeProto>,
    initializers: Vec<TensorProto>,
    tensors: &'a Tensors,
    weights_path: &'a Path,
}

fn int(name: &str, v: i64) -> AttributeProto {
    AttributeProto { name: name.into(), i: v, r#type: attribute_type::INT, ..Default::default() }
}

fn ints(name: &str, v: &[i64]) -> AttributeProto {
    AttributeProto { name: name.into(), ints: v.to_vec(), r#type: attribute_type::INTS, ..Default::default() }
}

impl Graph<'_> {
    fn node(&mut self, op: &str, inputs: &[&str], output: &str, attribute: Vec<AttributeProto>) -> String {
        self.nodes.push(NodeProto {
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![output.to_string()],
            name: format!("{op}_{}", self.nodes.len()),
            op_type: op.into(),
            attribute,
        });
        output.to_string()
    }

    /// Adds the checkpoint's tensor `name` as an initializer (checking its shape) and returns its name.
    fn weight(&mut self, name: &str, shape: &[usize]) -> Result<String> {
        let (have, data) = self.tensors.get(name).ok_or_else(|| Error::Invalid {
            path: self.weights_path.to_path_buf(),
            line: None,
            field: name.into(),
            message: "missing from the checkpoint".into(),
        })?;
        if have != shape {
            return Err(Error::Invalid {
                path: self.weights_path.to_path_buf(),
                line: None,
                field: name.into(),
                message: format!("shape {have:?}, learner.json's network needs {shape:?}"),
            });
        }
        self.constant(name, shape, data);
        Ok(name.to_string())
    }

    fn constant(&mut self, name: &str, shape: &[usize], data: &[f32]) {
        self.initializers.push(TensorProto {
            dims: shape.iter().map(|&d| d as i64).collect(),
            data_type: data_type::FLOAT,
            name: name.into(),
            raw_data: data.iter().flat_map(|v| v.to_le_bytes()).collect(),
        });
    }

    fn int64s(&mut self, name: &str, data: &[i64]) -> String {
        self.initializers.push(TensorProto {
            dims: vec![data.len() as i64],
            data_type: data_type::INT64,
            name: name.into(),
            raw_data: data.iter().flat_map(|v| v.to_le_bytes()).collect(),
        });
        name.to_string()
    }
}

fn value_info(name: &str, dims: &[Option<usize>], doc: &str) -> ValueInfoProto {
    let dim = dims
        .iter()
        .map(|d| match d {
            Some(v) => Dimension { dim_value: Some(*v as i64), dim_param: None },
            None => Dimension { dim_value: None, dim_param: Some("batch".into()) },
        })
        .collect();
    ValueInfoProto {
        name: name.into(),
        r#type: Some(TypeProto {
            tensor_type: Some(TensorTypeProto { elem_type: data_type::FLOAT, shape: Some(TensorShapeProto { dim }) }),
        }),
        doc_string: doc.into(),
    }
}

/// Output size of a valid convolution.
fn conv_out(n: usize, k: usize, s: usize) -> usize {
    (n - k) / s + 1
}

fn build_model(net: &NetSpec, tensors: &Tensors, config: Option<&Config>, weights_path: &Path) -> Result<ModelProto> {
    let mut g = Graph { nodes: Vec::new(), initializers: Vec::new(), tensors, weights_path };
    // The Nature-DQN body (valid convolutions, ReLU after each).
    let convs = [(32, 8, 4), (64, 4, 2), (64, 3, 1)];
    let (mut cin, mut h, mut w) = (net.in_channels, net.height, net.width);
    let mut x = "depth".to_string();
    for (i, &(cout, k, s)) in convs.iter().enumerate() {
        if h < k || w < k {
            return Err(Error::Argument(format!("a {}x{} image is too small for conv{} ({k}x{k})", net.width, net.height, i + 1)));
        }
        let wn = g.weight(&format!("conv{}.weight", i + 1), &[cout, cin, k, k])?;
        let bn = g.weight(&format!("conv{}.bias", i + 1), &[cout])?;
        let attrs = vec![ints("kernel_shape", &[k as i64, k as i64]), ints("strides", &[s as i64, s as i64])];
        let c = g.node("Conv", &[&x, &wn, &bn], &format!("conv{}", i + 1), attrs);
        x = g.node("Relu", &[&c], &format!("conv{}_relu", i + 1), vec![]);
        (cin, h, w) = (cout, conv_out(h, k, s), conv_out(w, k, s));
    }
    let flat = g.node("Flatten", &[&x], "features", vec![int("axis", 1)]);
    let body = if net.goal_features > 0 { g.node("Concat", &[&flat, "goal"], "features_goal", vec![int("axis", 1)]) } else { flat };
    let fin = cin * h * w + net.goal_features;
    // Dueling heads; noisy layers export their mean weights.
    let (wname, bname) = if net.rainbow() { ("weight_mu", "bias_mu") } else { ("weight", "bias") };
    let n = net.per_action();
    let head = |g: &mut Graph, stream: &str, out: usize| -> Result<String> {
        let w0 = g.weight(&format!("{stream}.0.{wname}"), &[net.hidden, fin])?;
        let b0 = g.weight(&format!("{stream}.0.{bname}"), &[net.hidden])?;
        let hid = g.node("Gemm", &[&body, &w0, &b0], &format!("{stream}_hidden"), vec![int("transB", 1)]);
        let hid = g.node("Relu", &[&hid], &format!("{stream}_relu"), vec![]);
        let w2 = g.weight(&format!("{stream}.2.{wname}"), &[out, net.hidden])?;
        let b2 = g.weight(&format!("{stream}.2.{bname}"), &[out])?;
        Ok(g.node("Gemm", &[&hid, &w2, &b2], stream, vec![int("transB", 1)]))
    };
    let value = head(&mut g, "value", n)?;
    let advantage = head(&mut g, "advantage", net.actions * n)?;
    let mut outputs = vec![value_info("q_values", &[None, Some(net.actions)], "Q per action (Rainbow: the expectation over the atoms)")];
    if net.rainbow() {
        // Per atom: logits = v + a − mean_a(a), p = softmax over the atoms, Q = p · z.
        let a_shape = g.int64s("advantage_shape", &[0, net.actions as i64, n as i64]);
        let v_shape = g.int64s("value_shape", &[0, 1, n as i64]);
        let a3 = g.node("Reshape", &[&advantage, &a_shape], "advantage_atoms", vec![]);
        let v3 = g.node("Reshape", &[&value, &v_shape], "value_atoms", vec![]);
        let mean = g.node("ReduceMean", &[&a3], "advantage_mean", vec![ints("axes", &[1]), int("keepdims", 1)]);
        let centred = g.node("Sub", &[&a3, &mean], "advantage_centred", vec![]);
        let logits = g.node("Add", &[&v3, &centred], "logits", vec![]);
        let dist = g.node("Softmax", &[&logits], "distribution", vec![int("axis", 2)]);
        g.constant("support", &[n], &net.support());
        g.node("MatMul", &[&dist, "support"], "q_values", vec![]);
        outputs.push(value_info("distribution", &[None, Some(net.actions), Some(n)], "C51 probabilities per action over the support"));
    } else {
        let mean = g.node("ReduceMean", &[&advantage], "advantage_mean", vec![ints("axes", &[1]), int("keepdims", 1)]);
        let centred = g.node("Sub", &[&advantage, &mean], "advantage_centred", vec![]);
        g.node("Add", &[&value, &centred], "q_values", vec![]);
    }
    let mut inputs = vec![value_info(
        "depth",
        &[None, Some(net.in_channels), Some(net.height), Some(net.width)],
        "normalised depth stack, oldest frame first (docs/ONNX.md)",
    )];
    if net.goal_features > 0 {
        inputs.push(value_info("goal", &[None, Some(net.goal_features)], "goal distance / arena diagonal, bearing / pi"));
    }
    let graph = GraphProto {
        node: g.nodes,
        name: format!("navrl_{}", net.algo),
        initializer: g.initializers,
        doc_string: "navrl Q-network (mean weights)".into(),
        input: inputs,
        output: outputs,
    };
    Ok(ModelProto {
        ir_version: IR_VERSION,
        producer_name: "navrl".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        doc_string: "A navrl agent's Q-network; inputs and their preprocessing: docs/ONNX.md".into(),
        graph: Some(graph),
        opset_import: vec![OperatorSetIdProto { domain: String::new(), version: OPSET }],
        metadata_props: metadata(net, config),
    })
}

/// What a robot-side node needs to feed the model, from the run's config.
fn metadata(net: &NetSpec, config: Option<&Config>) -> Vec<StringStringEntryProto> {
    let mut m = vec![("navrl.algo", net.algo.clone()), ("navrl.frame_stack", net.in_channels.to_string())];
    if let Some(c) = config {
        let e = &c.env;
        let enc = e.depth_encoding();
        let actions: Vec<String> = e.actions.iter().map(|(v, w)| format!("[{v}, {w}]")).collect();
        m.push(("navrl.config", c.name.clone()));
        m.push(("navrl.actions", format!("[{}]", actions.join(", "))));
        m.push(("navrl.depth_near_m", enc.near.to_string()));
        m.push(("navrl.depth_far_m", enc.far.to_string()));
        m.push(("navrl.no_return", if enc.no_return_far { "1.0" } else { "0.0" }.into()));
        m.push(("navrl.control_period_s", crate::sim::robot::CONTROL_PERIOD.to_string()));
    }
    m.into_iter().map(|(k, v)| StringStringEntryProto { key: k.into(), value: v }).collect()
}
