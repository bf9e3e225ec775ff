#include "app/editor/editor_doc.h"

#include "core/base/error.h"
#include "core/solve/fit.h"

namespace panoman::editor {

namespace {
bool sameVector(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return a.size() == b.size() && (a.size() == 0 || a == b);
}
}  // namespace

bool sameParams(const ModelParams& a, const ModelParams& b) {
  if (!sameVector(a.alpha, b.alpha)) return false;
  for (int k = 0; k < kModelKinds; ++k)
    for (int g = 0; g < kModelGroups; ++g)
      if (!sameVector(a.beta[k][g], b.beta[k][g])) return false;
  return true;
}

bool operator==(const EditorDoc& a, const EditorDoc& b) {
  if (!sameParams(a.params, b.params) || a.handles.size() != b.handles.size()) return false;
  for (std::size_t i = 0; i < a.handles.size(); ++i)
    if (a.handles[i].vertex != b.handles[i].vertex || a.handles[i].target != b.handles[i].target)
      return false;
  return a.jointsDeg == b.jointsDeg && a.rootOffset_m == b.rootOffset_m;
}

EditorDoc neutralDoc(const PanoManModel& model) {
  EditorDoc d;
  d.params = neutralParams(model);
  return d;
}

double& paramRef(ModelParams& params, const PanoManModel& model, const std::string& name) {
  const FitParam p = parseParam(name, model, "parameter");
  if (p.alpha) {
    if (params.alpha.size() < kModelShapeComponents) {
      const Eigen::Index old = params.alpha.size();
      params.alpha.conservativeResize(kModelShapeComponents);
      params.alpha.tail(kModelShapeComponents - old).setZero();
    }
    return params.alpha[p.index];
  }
  return params.beta[p.kind][p.group][p.index];
}

void UndoStack::reset(const EditorDoc& doc) {
  undo_.clear();
  redo_.clear();
  undo_.push_back(doc);
}

bool UndoStack::commit(const EditorDoc& doc) {
  if (!undo_.empty() && undo_.back() == doc) return false;
  undo_.push_back(doc);
  redo_.clear();
  while (undo_.size() > limit_ + 1) undo_.pop_front();
  return true;
}

bool UndoStack::undo(EditorDoc& doc) {
  if (!canUndo()) return false;
  redo_.push_back(undo_.back());
  undo_.pop_back();
  doc = undo_.back();
  return true;
}

bool UndoStack::redo(EditorDoc& doc) {
  if (redo_.empty()) return false;
  undo_.push_back(redo_.back());
  redo_.pop_back();
  doc = undo_.back();
  return true;
}

}  // namespace panoman::editor
