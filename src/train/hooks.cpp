// The list of a run's hooks and the plain after-step hook.
#include "train/hooks.h"

#include "common/check.h"
#include "nn/serialize.h"

namespace grasp::train {

void HookList::add(std::shared_ptr<TrainHook> hook) {
  GRASP_CHECK(hook != nullptr, "train hooks: expected a hook, got none");
  for (const auto& h : hooks_)
    GRASP_CHECK(h->name() != hook->name(), "train hooks: two hooks named '", hook->name(), "' (their states would mix)");
  hooks_.push_back(std::move(hook));
}

void HookList::after_step(const StepInfo& info) const {
  for (const auto& h : hooks_) h->after_step(info);
}

void HookList::after_epoch(int epoch) const {
  for (const auto& h : hooks_) h->after_epoch(epoch);
}

nlohmann::json HookList::state() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& h : hooks_) {
    nlohmann::json s = h->state();
    if (!s.is_null()) j[h->name()] = std::move(s);
  }
  return j;
}

void HookList::load_state(const nlohmann::json& states) {
  for (const auto& h : hooks_)
    if (states.contains(h->name())) h->load_state(states.at(h->name()));
}

std::map<std::string, StoredTensor> HookList::stored_tensors() const {
  std::map<std::string, StoredTensor> out;
  for (const auto& h : hooks_)
    for (const auto& [key, t] : h->tensors()) out.emplace("optim.hook." + h->name() + "." + key, nn::to_stored(t));
  return out;
}

void HookList::load_tensors(const SafeTensorsFile& file) const {
  for (const auto& h : hooks_)
    for (const auto& [key, t] : h->tensors()) {
      const std::string name = "optim.hook." + h->name() + "." + key;
      const auto it = file.tensors.find(name);
      GRASP_CHECK(it != file.tensors.end(), file.source, ": cannot resume: the checkpoint lacks ", name,
                  " (written by a run without the hook '", h->name(), "')");
      ag::Tensor stored = nn::to_tensor(it->second);
      GRASP_CHECK(stored.shape() == t.shape(), file.source, ": cannot resume: ", name, " has shape ", stored.shape(),
                  ", expected ", t.shape());
      ag::Tensor live = t;
      live.copy_(stored);
    }
}

namespace {

class AfterStepHook : public TrainHook {
 public:
  AfterStepHook(std::string name, std::function<void(const StepInfo&)> fn) : name_(std::move(name)), fn_(std::move(fn)) {}
  std::string name() const override { return name_; }
  void after_step(const StepInfo& info) override { fn_(info); }

 private:
  std::string name_;
  std::function<void(const StepInfo&)> fn_;
};

}  // namespace

std::shared_ptr<TrainHook> after_step_hook(std::string name, std::function<void(const StepInfo&)> fn) {
  return std::make_shared<AfterStepHook>(std::move(name), std::move(fn));
}

}  // namespace grasp::train
