#pragma once

#include <string>
#include <vector>

#include "pallet/core/camera_hint.h"

namespace pallet {

// A minimal streaming JSON writer for the product's outputs (truth.json, results). Keys and
// values are added in order; commas and nesting are handled. Non-finite numbers become null.
class JsonWriter {
 public:
  JsonWriter& BeginObject();
  JsonWriter& EndObject();
  JsonWriter& BeginArray();
  JsonWriter& EndArray();
  JsonWriter& Key(const std::string& key);
  JsonWriter& Value(const std::string& value);
  JsonWriter& Value(const char* value) { return Value(std::string(value)); }
  JsonWriter& Value(double value);
  JsonWriter& Value(int value) { return Value(static_cast<long long>(value)); }
  JsonWriter& Value(long long value);
  JsonWriter& Value(unsigned long long value);
  JsonWriter& Value(bool value);
  JsonWriter& Null();
  // An array of numbers.
  JsonWriter& Numbers(const std::vector<double>& values);

  const std::string& str() const { return out_; }

 private:
  void BeforeValue();
  void WriteString(const std::string& value);

  std::string out_;
  // Per open container: whether it already holds an element.
  std::vector<bool> has_element_;
  bool after_key_ = false;
};

// The hint as the "camera_hint" key's object (written only when the hint is present).
void WriteCameraHint(JsonWriter& json, const CameraHint& hint);

}  // namespace pallet
