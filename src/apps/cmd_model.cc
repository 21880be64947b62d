// pallet model --json [--side short|long]: the EPAL model's parts and faces, for tools outside
// the product (e.g. scripts/blender_crosscheck.py builds its own pallet from this).
#include <iostream>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "../core/json_writer.h"
#include "args.h"
#include "commands.h"
#include "pallet/model/eur_pallet.h"

namespace pallet::apps {
namespace {

const char kUsage[] =
    "usage: pallet model --json [--side short|long]\n"
    "  prints the EPAL 1 model as JSON on stdout: its 20 parts (kind, index, box min/max in\n"
    "  metres, body coordinates: X along the 1200 mm length, Y across the 800 mm width, Z up\n"
    "  from the underside) and, for each side (or only --side), body_from_pallet (4x4, maps the\n"
    "  side's pallet frame into body coordinates), the face's size and its two pockets\n";

struct ModelArgs {
  std::vector<PalletSide> sides;
};

ModelArgs ParseArgs(const Args& args) {
  const ArgParser parser(args, {"side"}, {"json"});
  if (!parser.Positional().empty()) {
    throw UsageError("unexpected argument '" + parser.Positional()[0] + "'");
  }
  if (!parser.Has("json")) throw UsageError("--json is required (the only output format)");
  ModelArgs parsed;
  if (parser.Has("side")) {
    PalletSide side;
    if (!ParsePalletSide(parser.Get("side"), &side)) {
      throw UsageError("--side must be short or long, got '" + parser.Get("side") + "'");
    }
    parsed.sides = {side};
  } else {
    parsed.sides = {PalletSide::kShort, PalletSide::kLong};
  }
  return parsed;
}

void WriteVector(JsonWriter* json, const Eigen::Vector3d& v) {
  json->Numbers({v.x(), v.y(), v.z()});
}

void WriteMatrix(JsonWriter* json, const Eigen::Matrix4d& m) {
  json->BeginArray();
  for (int r = 0; r < 4; ++r) json->Numbers({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  json->EndArray();
}

void WriteRect(JsonWriter* json, const FaceRect& rect) {
  json->BeginObject();
  json->Key("x_min").Value(rect.x_min);
  json->Key("y_min").Value(rect.y_min);
  json->Key("x_max").Value(rect.x_max);
  json->Key("y_max").Value(rect.y_max);
  json->Key("width").Value(rect.Width());
  json->Key("height").Value(rect.Height());
  json->EndObject();
}

int Run(const ModelArgs& parsed) {
  const EurPalletModel& model = StandardEurPallet();
  const EpalDimensions& d = model.dimensions();
  JsonWriter json;
  json.BeginObject();
  json.Key("model").Value("EPAL 1 (EN 13698-1)");
  json.Key("units").Value("m");
  json.Key("body_frame").Value("X along the length, Y across the width, Z up from the underside");
  json.Key("size").Numbers({d.length_mm * 1e-3, d.width_mm * 1e-3, d.height_mm * 1e-3});
  json.Key("parts").BeginArray();
  for (const PalletPart& part : model.body_parts()) {
    json.BeginObject();
    json.Key("kind").Value(ToString(part.kind));
    json.Key("index").Value(part.index);
    json.Key("min");
    WriteVector(&json, part.box.min());
    json.Key("max");
    WriteVector(&json, part.box.max());
    json.EndObject();
  }
  json.EndArray();
  json.Key("sides").BeginObject();
  for (const PalletSide side : parsed.sides) {
    const PalletFace& face = model.Face(side);
    json.Key(ToString(side)).BeginObject();
    json.Key("body_from_pallet");
    WriteMatrix(&json, model.BodyFromPallet(side).matrix());
    json.Key("width").Value(face.width_m);
    json.Key("height").Value(face.height_m);
    json.Key("depth").Value(model.DepthM(side));
    json.Key("bounds");
    WriteRect(&json, face.bounds);
    json.Key("pockets").BeginArray();
    for (const FaceRect& pocket : face.pockets) WriteRect(&json, pocket);
    json.EndArray();
    json.EndObject();
  }
  json.EndObject();
  json.EndObject();
  std::cout << json.str() << "\n";
  return 0;
}

}  // namespace

int RunModel(const Args& args) {
  return RunSubcommand<ModelArgs>("model", kUsage, args, ParseArgs, Run);
}

}  // namespace pallet::apps
