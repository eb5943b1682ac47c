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

use std::path::{Path, PathBuf};

use prost::Message;

use crate::config::Config;
use crate::error::{Error, Result};
use crate::nn::checkpoint::{load_weights, read_net_config};
use crate::nn::{Algo, QNet, QNetConfig};
use proto::*;

/// ONNX operator set the graph is written against.
pub const OPSET: i64 = 13;
/// ONNX IR version matching [`OPSET`].
pub const IR_VERSION: i64 = 7;

/// What [`export_onnx`] wrote.
#[derive(Debug, Clone)]
pub struct Exported {
    /// The checkpoint exported.
    pub checkpoint: PathBuf,
    /// Set when a corrupt `latest` was passed over for `previous`.
    pub warning: Option<String>,
    /// The network: `learner.json`'s `net`.
    pub net: QNetConfig,
    /// The model's size, bytes.
    pub bytes: usize,
}

/// Writes the online network of the checkpoint at `target` (a run or checkpoint directory,
/// verified; or a checkpoint's `agent/learner` directory itself) as an ONNX model to `out`
/// (atomically).
pub fn export_onnx(target: &Path, out: &Path) -> Result<Exported> {
    let (checkpoint, warning, learner) = if target.join("learner.json").is_file() {
        // Two levels up from `agent/learner`; a relative `agent/learner` has "" there, which names the current folder.
        let checkpoint = match target.parent().and_then(Path::parent) {
            Some(p) if p.as_os_str().is_empty() => PathBuf::from("."),
            Some(p) => p.to_path_buf(),
            None => target.to_path_buf(),
        };
        (checkpoint, None, target.to_path_buf())
    } else {
        let (checkpoint, warning) = crate::checkpoint::find_verified_checkpoint(target)?;
        let agent = checkpoint.join("agent");
        if agent.join(crate::agent::member_dir(1)).is_dir() {
            // One ONNX model is one network; the ensemble acts on several networks' mean Q.
            return Err(Error::Argument(format!(
                "{} holds an ensemble of networks (`[agent] ensemble`), and an ONNX model is one network: export a member \
                 (`--checkpoint {}`), knowing that the ensemble acts on the mean Q of all of them",
                checkpoint.display(),
                agent.join(crate::agent::member_dir(0)).display()
            )));
        }
        let learner = agent.join(crate::agent::member_dir(0));
        (checkpoint, warning, learner)
    };
    // The learner's own loading path: its network config, its layout, its shape checks.
    let cfg = read_net_config(&learner)?;
    let net = QNet::new(&cfg).map_err(|e| Error::Invalid {
        path: learner.join("learner.json"),
        line: None,
        field: "net".into(),
        message: e.to_string(),
    })?;
    let mut params = vec![0f32; net.num_params()];
    load_weights(&learner.join("online.safetensors"), &net.layout, &mut params)?;
    let run = crate::checkpoint::run_of_checkpoint(&checkpoint);
    let config = match &run {
        Some(r) if r.join("config.toml").exists() => Some(Config::load(&r.join("config.toml"))?),
        _ => None,
    };
    let model = build_model(&net, &params, config.as_ref());
    let encoded = model.encode_to_vec();
    crate::fsutil::atomic_write(out, &encoded)?;
    Ok(Exported { checkpoint, warning, net: cfg, bytes: encoded.len() })
}

/// Builds the graph as nodes and initializers.
struct Graph<'a> {
    nodes: Vec<NodeProto>,
    initializers: Vec<TensorProto>,
    net: &'a QNet,
    params: &'a [f32],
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

    /// Adds the network's tensor `name` (a layout entry) as an initializer and returns its name.
    fn weight(&mut self, name: &str) -> String {
        let entry = self.net.layout.get(name).unwrap_or_else(|| panic!("`{name}` is not a tensor of QNet's layout"));
        let params = self.params;
        self.constant(name, &entry.shape, &params[entry.range()]);
        name.to_string()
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

fn build_model(net: &QNet, params: &[f32], config: Option<&Config>) -> ModelProto {
    let cfg = &net.cfg;
    let rainbow = cfg.algo == Algo::Rainbow;
    let mut g = Graph { nodes: Vec::new(), initializers: Vec::new(), net, params };
    // The Nature-DQN body (valid convolutions, ReLU after each).
    let mut x = "depth".to_string();
    for (i, conv) in net.convs.iter().enumerate() {
        let wn = g.weight(&format!("conv{}.weight", i + 1));
        let bn = g.weight(&format!("conv{}.bias", i + 1));
        let (k, s) = (conv.k as i64, conv.stride as i64);
        let attrs = vec![ints("kernel_shape", &[k, k]), ints("strides", &[s, s])];
        let c = g.node("Conv", &[&x, &wn, &bn], &format!("conv{}", i + 1), attrs);
        x = g.node("Relu", &[&c], &format!("conv{}_relu", i + 1), vec![]);
    }
    let flat = g.node("Flatten", &[&x], "features", vec![int("axis", 1)]);
    let body = if cfg.goal_features > 0 { g.node("Concat", &[&flat, "goal"], "features_goal", vec![int("axis", 1)]) } else { flat };
    // Dueling heads; noisy layers export their mean weights.
    let (wname, bname) = if rainbow { ("weight_mu", "bias_mu") } else { ("weight", "bias") };
    let n = cfg.atoms_out();
    let head = |g: &mut Graph, stream: &str| -> String {
        let w0 = g.weight(&format!("{stream}.0.{wname}"));
        let b0 = g.weight(&format!("{stream}.0.{bname}"));
        let hid = g.node("Gemm", &[&body, &w0, &b0], &format!("{stream}_hidden"), vec![int("transB", 1)]);
        let hid = g.node("Relu", &[&hid], &format!("{stream}_relu"), vec![]);
        let w2 = g.weight(&format!("{stream}.2.{wname}"));
        let b2 = g.weight(&format!("{stream}.2.{bname}"));
        g.node("Gemm", &[&hid, &w2, &b2], stream, vec![int("transB", 1)])
    };
    let value = head(&mut g, "value");
    let advantage = head(&mut g, "advantage");
    let mut outputs = vec![value_info("q_values", &[None, Some(cfg.actions)], "Q per action (Rainbow: the expectation over the atoms)")];
    if rainbow {
        // Per atom: logits = v + a − mean_a(a), p = softmax over the atoms, Q = p · z.
        let a_shape = g.int64s("advantage_shape", &[0, cfg.actions as i64, n as i64]);
        let v_shape = g.int64s("value_shape", &[0, 1, n as i64]);
        let a3 = g.node("Reshape", &[&advantage, &a_shape], "advantage_atoms", vec![]);
        let v3 = g.node("Reshape", &[&value, &v_shape], "value_atoms", vec![]);
        let mean = g.node("ReduceMean", &[&a3], "advantage_mean", vec![ints("axes", &[1]), int("keepdims", 1)]);
        let centred = g.node("Sub", &[&a3, &mean], "advantage_centred", vec![]);
        let logits = g.node("Add", &[&v3, &centred], "logits", vec![]);
        let dist = g.node("Softmax", &[&logits], "distribution", vec![int("axis", 2)]);
        g.constant("support", &[n], &cfg.support());
        g.node("MatMul", &[&dist, "support"], "q_values", vec![]);
        outputs.push(value_info("distribution", &[None, Some(cfg.actions), Some(n)], "C51 probabilities per action over the support"));
    } else {
        let mean = g.node("ReduceMean", &[&advantage], "advantage_mean", vec![ints("axes", &[1]), int("keepdims", 1)]);
        let centred = g.node("Sub", &[&advantage, &mean], "advantage_centred", vec![]);
        g.node("Add", &[&value, &centred], "q_values", vec![]);
    }
    let mut inputs = vec![value_info(
        "depth",
        &[None, Some(cfg.in_channels), Some(cfg.height), Some(cfg.width)],
        "normalised depth stack, oldest frame first (docs/ONNX.md)",
    )];
    if cfg.goal_features > 0 {
        // Without a config only the goal's two features can be named.
        let layout = config.map_or(crate::env::FeatureLayout { goal: true, sectors: 0, odometry: false }, |c| c.env.feature_layout());
        let mut parts = Vec::new();
        if layout.goal {
            parts.push("goal distance / arena diagonal, bearing / pi".to_string());
        }
        if layout.sectors > 0 {
            parts.push(format!("{} laser range sectors, min(range, far) / far", layout.sectors));
        }
        if layout.odometry {
            parts.push("odometry v / v_max, omega / omega_max".to_string());
        }
        let doc = format!("{} (docs/ONNX.md)", parts.join(", then "));
        inputs.push(value_info("goal", &[None, Some(cfg.goal_features)], &doc));
    }
    let graph = GraphProto {
        node: g.nodes,
        name: format!("navrl_{}", cfg.algo.name()),
        initializer: g.initializers,
        doc_string: "navrl Q-network (mean weights)".into(),
        input: inputs,
        output: outputs,
    };
    ModelProto {
        ir_version: IR_VERSION,
        producer_name: "navrl".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        doc_string: "A navrl agent's Q-network; inputs and their preprocessing: docs/ONNX.md".into(),
        graph: Some(graph),
        opset_import: vec![OperatorSetIdProto { domain: String::new(), version: OPSET }],
        metadata_props: metadata(cfg, config),
    }
}

/// What a robot-side node needs to feed the model, from the run's config.
fn metadata(net: &QNetConfig, config: Option<&Config>) -> Vec<StringStringEntryProto> {
    let mut m = vec![("navrl.algo", net.algo.name().to_string()), ("navrl.frame_stack", net.in_channels.to_string())];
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
        if e.range_sectors > 0 {
            m.push(("navrl.range_sectors", e.range_sectors.to_string()));
            m.push(("navrl.range_sectors_far_m", e.range_sectors_far_m.to_string()));
            m.push(("navrl.range_sectors_scale", e.range_sectors_scale.to_string()));
        }
        if e.odometry {
            let (v, w) = e.odometry_norm();
            m.push(("navrl.odometry_norm", format!("[{v}, {w}]")));
            m.push(("navrl.odometry_scale", e.odometry_scale.to_string()));
        }
    }
    m.into_iter().map(|(k, v)| StringStringEntryProto { key: k.into(), value: v }).collect()
}
