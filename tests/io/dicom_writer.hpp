// Writing DICOM test series with GDCM: slices of a real volume put into a copy of the real
// CT_small.dcm (its explicit VR little-endian layout, its tags), with the geometry, rescale,
// names and numbering each test chooses; and copies of real files with new positions and
// UIDs, their (possibly compressed) pixel data untouched.
#pragma once

#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gdcmDataSet.h>
#include <gdcmReader.h>
#include <gdcmWriter.h>

#include "saddle/volume.hpp"

namespace saddle::test {

inline std::string dicom_data(const std::string& name) { return std::string(SADDLE_TEST_DATA) + "/dicom/" + name; }

struct DicomField {
  gdcm::Tag tag;
  gdcm::VR vr;
  std::string value;  // text; for US a decimal number
};

inline void set_field(gdcm::DataSet& ds, const DicomField& f) {
  gdcm::DataElement de(f.tag);
  de.SetVR(f.vr);
  if (f.vr == gdcm::VR::US) {
    const auto v = static_cast<std::uint16_t>(std::stoul(f.value));
    de.SetByteValue(reinterpret_cast<const char*>(&v), 2);
  } else {
    std::string text = f.value;
    if (text.size() % 2 == 1) text.push_back(f.vr == gdcm::VR::UI ? '\0' : ' ');
    de.SetByteValue(text.data(), static_cast<std::uint32_t>(text.size()));
  }
  ds.Replace(de);
}

// Copies `src` to `dst` with `fields` replaced and `remove` dropped.
inline void rewrite_dicom(const std::filesystem::path& src, const std::filesystem::path& dst,
                          const std::vector<DicomField>& fields, const std::vector<gdcm::Tag>& remove = {},
                          const std::function<void(gdcm::DataSet&)>& edit = {}) {
  gdcm::Reader reader;
  reader.SetFileName(src.c_str());
  if (!reader.Read()) throw std::runtime_error("cannot read " + src.string());
  gdcm::DataSet& ds = reader.GetFile().GetDataSet();
  for (const DicomField& f : fields) set_field(ds, f);
  for (const gdcm::Tag& t : remove) ds.Remove(t);
  if (edit) edit(ds);
  gdcm::Writer writer;
  writer.SetFile(reader.GetFile());
  writer.SetFileName(dst.c_str());
  if (!writer.Write()) throw std::runtime_error("cannot write " + dst.string());
}

inline std::string ds_text(double v) { return fmt::format("{:.16g}", v); }
inline std::string ds_list(const std::vector<double>& values) {
  std::string s;
  for (double v : values) {
    if (!s.empty()) s += '\\';
    s += ds_text(v);
  }
  return s;
}

const gdcm::Tag kTagRows(0x0028, 0x0010), kTagColumns(0x0028, 0x0011), kTagPixelData(0x7fe0, 0x0010),
    kTagPosition(0x0020, 0x0032), kTagOrientation(0x0020, 0x0037), kTagPixelSpacing(0x0028, 0x0030),
    kTagSeriesUid(0x0020, 0x000e), kTagSopUid(0x0008, 0x0018), kTagInstanceNumber(0x0020, 0x0013),
    kTagSlope(0x0028, 0x1053), kTagIntercept(0x0028, 0x1052), kTagSliceThickness(0x0018, 0x0050),
    kTagDescription(0x0008, 0x103e), kTagModality(0x0008, 0x0060);

// How to write a volume as a series.
struct SeriesSpec {
  std::string uid = "1.2.826.0.1.3680043.2.1125.1";
  std::string description = "generated from a real volume";
  std::array<double, 6> orientation{1, 0, 0, 0, 1, 0};
  std::array<double, 2> pixel_spacing{1, 1};  // between rows, between columns
  // Position of slice k; default: origin + k * slice_spacing * normal.
  std::function<std::array<double, 3>(int)> position;
  std::array<double, 3> origin{0, 0, 0};
  double slice_spacing = 1;
  std::string slope = "1", intercept = "0";
  // File name of slice k (default: shuffled), InstanceNumber of slice k (default: reversed).
  std::function<std::string(int)> name;
  std::function<int(int)> instance;
  std::vector<int> skip;  // slices not written
  // Stored sample of the volume's value v (int16).
  std::function<std::int16_t(double)> stored = [](double v) { return static_cast<std::int16_t>(v); };
};

inline std::array<double, 3> spec_normal(const SeriesSpec& s) {
  const auto& o = s.orientation;
  return {o[1] * o[5] - o[2] * o[4], o[2] * o[3] - o[0] * o[5], o[0] * o[4] - o[1] * o[3]};
}

// Writes slice k of `volume` (its (i, j) plane at k) as one file per slice into `dir`.
inline void write_series(const Volume& volume, const std::filesystem::path& dir, const SeriesSpec& spec) {
  std::filesystem::create_directories(dir);
  const auto nx = volume.dims()[0], ny = volume.dims()[1], nz = volume.dims()[2];
  const auto normal = spec_normal(spec);
  for (int k = 0; k < nz; ++k) {
    if (std::find(spec.skip.begin(), spec.skip.end(), k) != spec.skip.end()) continue;
    std::vector<std::int16_t> pixels(static_cast<std::size_t>(nx * ny));
    for (std::int64_t j = 0; j < ny; ++j) {
      for (std::int64_t i = 0; i < nx; ++i) pixels[static_cast<std::size_t>(i + nx * j)] = spec.stored(volume.value(i, j, k));
    }
    std::array<double, 3> p{};
    if (spec.position) {
      p = spec.position(k);
    } else {
      for (int a = 0; a < 3; ++a) p[a] = spec.origin[a] + k * spec.slice_spacing * normal[a];
    }
    const std::string name = spec.name ? spec.name(k) : fmt::format("IM{:04d}.dcm", (k * 17 + 5) % nz);
    const int instance = spec.instance ? spec.instance(k) : static_cast<int>(nz) - k;
    rewrite_dicom(dicom_data("CT_small.dcm"), dir / name,
                  {{kTagRows, gdcm::VR::US, std::to_string(ny)},
                   {kTagColumns, gdcm::VR::US, std::to_string(nx)},
                   {kTagPosition, gdcm::VR::DS, ds_list({p[0], p[1], p[2]})},
                   {kTagOrientation, gdcm::VR::DS,
                    ds_list({spec.orientation[0], spec.orientation[1], spec.orientation[2], spec.orientation[3],
                             spec.orientation[4], spec.orientation[5]})},
                   {kTagPixelSpacing, gdcm::VR::DS, ds_list({spec.pixel_spacing[0], spec.pixel_spacing[1]})},
                   {kTagSeriesUid, gdcm::VR::UI, spec.uid},
                   {kTagSopUid, gdcm::VR::UI, fmt::format("{}.{}", spec.uid, k + 1)},
                   {kTagInstanceNumber, gdcm::VR::IS, std::to_string(instance)},
                   {kTagSlope, gdcm::VR::DS, spec.slope},
                   {kTagIntercept, gdcm::VR::DS, spec.intercept},
                   // A SliceThickness that disagrees with the positions: it must not be used.
                   {kTagSliceThickness, gdcm::VR::DS, "7"},
                   {kTagDescription, gdcm::VR::LO, spec.description}},
                  {}, [&](gdcm::DataSet& ds) {
                    gdcm::DataElement de(kTagPixelData);
                    de.SetVR(gdcm::VR::OW);
                    de.SetByteValue(reinterpret_cast<const char*>(pixels.data()),
                                    static_cast<std::uint32_t>(pixels.size() * 2));
                    ds.Replace(de);
                  });
  }
}

}  // namespace saddle::test
