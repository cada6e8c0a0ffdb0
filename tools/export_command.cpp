// export: a workspace's model, features and matches in the layouts of other tools (nerfstudio,
// Gaussian-splatting trainers, COLMAP's database); pipeline/export.h.
#include <memory>

#include "commands.h"
#include "mvr/core/logging.h"
#include "mvr/pipeline/export.h"

namespace mvr::tools {

RunFn AddExport(CLI::App* sub) {
  struct Args {
    std::string workspace, format;
    ExportOptions options;
  };
  auto a = std::make_shared<Args>();
  sub->add_option("WS", a->workspace,
                  "Workspace of a reconstruction (sparse/, features/, matches/)")
      ->required();
  sub->add_option("--format", a->format,
                  "nerfstudio (transforms.json), undistorted (PINHOLE images and model for "
                  "Gaussian splatting) or colmap-db (COLMAP database.db)")
      ->required()
      ->check(CLI::IsMember({"nerfstudio", "undistorted", "colmap-db"}));
  sub->add_option("--out", a->options.out_dir, "Output folder")->required();
  sub->add_option("--model", a->options.model_index, "Which model of WS/sparse/ (0 = the largest)")
      ->capture_default_str();
  return [a] {
    ExportFormatFromName(a->format, &a->options.format);
    const ExportSummary s = ExportWorkspace(Workspace::Open(a->workspace), a->options);
    LogInfo("exported {} images, {} cameras, {} points, {} pairs as {} to {}", s.num_images,
            s.num_cameras, s.num_points3D, s.num_pairs, a->format, a->options.out_dir);
    return kExitOk;
  };
}

}  // namespace mvr::tools
