//! Finding a NaN or infinite weight in a loaded model, so a bad checkpoint is refused by name
//! when it is loaded instead of generating NaN motions (issue #18).

use burn::module::Module;

/// Collects the first float parameter holding a NaN or ±inf.
#[derive(Default)]
struct NonFiniteFinder {
    path: Vec<String>,
    found: Option<String>,
}

impl burn::module::ModuleVisitor for NonFiniteFinder {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn visit_float<const D: usize>(
        &mut self,
        param: &burn::module::Param<burn::tensor::Tensor<D>>,
    ) {
        if self.found.is_some() {
            return;
        }
        let values = param.val().into_data().convert::<f32>();
        let bad = match values.as_slice::<f32>() {
            Ok(v) => v.iter().any(|x| !x.is_finite()),
            Err(_) => false,
        };
        if bad {
            let module = self.path.join(".");
            self.found = Some(if module.is_empty() {
                "(top level)".into()
            } else {
                module
            });
        }
    }
}

/// The module path of the first parameter of `module` that holds a non-finite value (the
/// module it belongs to, e.g. `Camd.decoder.layers.0`), if any:
/// a checkpoint with NaN weights would otherwise generate NaN motions without a word (issue
/// #18). Reads every weight once (≈ 50 ms for the paper's 45.8 M parameters).
pub fn non_finite_param<M: Module>(module: &M) -> Option<String> {
    let mut finder = NonFiniteFinder::default();
    module.visit(&mut finder);
    finder.found
}
