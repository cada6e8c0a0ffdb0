#include "mvr/core/camera_models.h"

namespace mvr {

CameraModelId CameraModelIdFromName(std::string_view name) {
  for (CameraModelId id : kAllCameraModels) {
    if (name == CameraModelName(id)) return id;
  }
  return CameraModelId::kInvalid;
}

const char* CameraModelName(CameraModelId id) {
  if (id == CameraModelId::kInvalid) return "INVALID";
  return VisitCameraModel(id, [](auto model) { return decltype(model)::kName; });
}

int CameraModelNumParams(CameraModelId id) {
  if (id == CameraModelId::kInvalid) return -1;
  return VisitCameraModel(id, [](auto model) { return decltype(model)::kNumParams; });
}

CameraModelId CameraModelIdFromInt(int id) {
  for (CameraModelId m : kAllCameraModels) {
    if (static_cast<int>(m) == id) return m;
  }
  return CameraModelId::kInvalid;
}

}  // namespace mvr
