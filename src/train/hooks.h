// Hooks around the training loop's steps and epochs (Detectron2's HookBase, Lightning's callbacks):
// what happens after an optimizer step or an epoch besides the step itself, with its own resumable state.
#pragma once
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/safetensors.h"
#include "nn/module.h"

namespace grasp::train {

// Where the loop is when a hook runs.
struct StepInfo {
  int epoch = 0;        // 0-based
  int batches_done = 0; // in this epoch, this step included
  long step = 0;        // global, from 1
  bool applied = true;  // false: skipped for a non-finite loss or gradient (nothing was updated)
};

class TrainHook {
 public:
  virtual ~TrainHook() = default;
  // Names its state in the checkpoint; unique among a run's hooks.
  virtual std::string name() const = 0;
  virtual void after_step(const StepInfo&) {}
  // After an epoch's metrics are in (before its checkpoints are written).
  virtual void after_epoch(int /*epoch*/) {}
  // What an exact resume needs besides tensors (null: nothing), saved in every checkpoint and given
  // back to load_state on --resume.
  virtual nlohmann::json state() const { return nullptr; }
  virtual void load_state(const nlohmann::json& /*state*/) {}
  // Tensors an exact resume needs (e.g. a teacher's weights), live: saved in every checkpoint under
  // "optim.hook.NAME." (training state, which weight loaders and export leave out), copied back into
  // these same tensors on --resume.
  virtual nn::NamedTensors tensors() const { return {}; }
};

// The hooks of one run, called in order.
class HookList {
 public:
  void add(std::shared_ptr<TrainHook> hook);
  void after_step(const StepInfo& info) const;
  void after_epoch(int epoch) const;
  nlohmann::json state() const;                   // {name: state} of the hooks that have one
  void load_state(const nlohmann::json& states);  // each hook its own entry (absent: left as it is)
  // Every hook's tensors under "optim.hook.NAME.", and back from a checkpoint (each must be there).
  std::map<std::string, StoredTensor> stored_tensors() const;
  void load_tensors(const SafeTensorsFile& file) const;
  size_t size() const { return hooks_.size(); }

 private:
  std::vector<std::shared_ptr<TrainHook>> hooks_;
};

// A hook that calls `fn` after every step (RunOptions::after_step).
std::shared_ptr<TrainHook> after_step_hook(std::string name, std::function<void(const StepInfo&)> fn);

}  // namespace grasp::train
