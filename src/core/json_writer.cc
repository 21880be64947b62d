#include "json_writer.h"

#include <cmath>
#include <cstdio>

namespace pallet {

void JsonWriter::BeforeValue() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (!has_element_.empty()) {
    if (has_element_.back()) out_ += ", ";
    has_element_.back() = true;
  }
}

JsonWriter& JsonWriter::BeginObject() {
  BeforeValue();
  out_ += '{';
  has_element_.push_back(false);
  return *this;
}

JsonWriter& JsonWriter::EndObject() {
  out_ += '}';
  has_element_.pop_back();
  return *this;
}

JsonWriter& JsonWriter::BeginArray() {
  BeforeValue();
  out_ += '[';
  has_element_.push_back(false);
  return *this;
}

JsonWriter& JsonWriter::EndArray() {
  out_ += ']';
  has_element_.pop_back();
  return *this;
}

JsonWriter& JsonWriter::Key(const std::string& key) {
  BeforeValue();
  WriteString(key);
  out_ += ": ";
  after_key_ = true;
  return *this;
}

JsonWriter& JsonWriter::Value(const std::string& value) {
  BeforeValue();
  WriteString(value);
  return *this;
}

void JsonWriter::WriteString(const std::string& value) {
  out_ += '"';
  for (const char c : value) {
    switch (c) {
      case '"':
        out_ += "\\\"";
        break;
      case '\\':
        out_ += "\\\\";
        break;
      case '\n':
        out_ += "\\n";
        break;
      case '\t':
        out_ += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buffer[8];
          std::snprintf(buffer, sizeof(buffer), "\\u%04x", c);
          out_ += buffer;
        } else {
          out_ += c;
        }
    }
  }
  out_ += '"';
}

JsonWriter& JsonWriter::Value(double value) {
  if (!std::isfinite(value)) return Null();
  if (value == 0.0) value = 0.0;  // no "-0"
  BeforeValue();
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.10g", value);
  out_ += buffer;
  return *this;
}

JsonWriter& JsonWriter::Value(long long value) {
  BeforeValue();
  out_ += std::to_string(value);
  return *this;
}

JsonWriter& JsonWriter::Value(unsigned long long value) {
  BeforeValue();
  out_ += std::to_string(value);
  return *this;
}

JsonWriter& JsonWriter::Value(bool value) {
  BeforeValue();
  out_ += value ? "true" : "false";
  return *this;
}

JsonWriter& JsonWriter::Null() {
  BeforeValue();
  out_ += "null";
  return *this;
}

JsonWriter& JsonWriter::Numbers(const std::vector<double>& values) {
  BeginArray();
  for (double v : values) Value(v);
  return EndArray();
}

void WriteCameraHint(JsonWriter& json, const CameraHint& h) {
  if (!h.present) return;
  const cv::Rect& r = h.exposure_region_px;
  json.Key("camera_hint").BeginObject();
  json.Key("exposure_factor").Value(h.exposure_factor);
  json.Key("exposure_region_px").BeginObject();
  json.Key("x").Value(r.x).Key("y").Value(r.y);
  json.Key("width").Value(r.width).Key("height").Value(r.height);
  json.EndObject();
  json.Key("window_mean_grey").Value(h.mean_grey);
  json.Key("window_saturated_share").Value(h.saturated_share);
  json.Key("advice").Value(h.advice);
  json.EndObject();
}

}  // namespace pallet
