// A sample of ParaView's ColorMaps.json (Kitware, BSD-3-Clause; the
// presets named in tf_io_test.cc), in the file's own layout, for the
// transfer-function file tests.
#pragma once

namespace vopt::engine::test_data {

// ParaView's layout: an array of preset objects, two-space indent, one
// number a line, and a comma after the last preset (and, here, after the
// last number of one list) as ParaView's own file has.
const char kColorMaps[] = R"json([
  {
    "ColorSpace": "Diverging",
    "Name": "Cool to Warm",
    "NanColor": [
      1,
      1,
      0
    ],
    "DefaultMap": true,
    "RGBPoints": [
      0,
      0.23137254902,
      0.298039215686,
      0.752941176471,
      0.5,
      0.865,
      0.865,
      0.865,
      1,
      0.705882352941,
      0.0156862745098,
      0.149019607843
    ]
  },
  {
    "ColorSpace": "Lab",
    "Creator": "Francesca Samsel",
    "Name": "Cool to Warm (Extended)",
    "DefaultMap": true,
    "NanColor": [
      0.25,
      0,
      0
    ],
    "RGBPoints": [
      0,
      0,
      0,
      0.34902,
      0.5,
      0.988235,
      0.960784,
      0.901961,
      0.5,
      0.941176,
      0.984314,
      0.988235,
      1,
      0.34902,
      0.070588,
      0.211765,
    ]
  },
  {
    "ColorSpace": "Diverging",
    "Name": "Warm to Cool",
    "RGBPoints": [
      0,
      0.705882352941,
      0.0156862745098,
      0.149019607843,
      0.5,
      0.865,
      0.865,
      0.865,
      1,
      0.23137254902,
      0.298039215686,
      0.752941176471
    ]
  },
  {
    "ColorSpace": "HSV",
    "Name": "Blue to Red Rainbow",
    "NanColor": [
      0.498039215686,
      0.498039215686,
      0.498039215686
    ],
    "RGBPoints": [
      0,
      0,
      0,
      1,
      1,
      1,
      0,
      0
    ]
  },
  {
    "ColorSpace": "HSV",
    "HSVWrap": true,
    "Name": "Blue to Red Wrapped",
    "RGBPoints": [
      0,
      0,
      0,
      1,
      1,
      1,
      0,
      0
    ]
  },
  {
    "ColorSpace": "Diverging",
    "Name": "Red to Blue Saturated",
    "RGBPoints": [
      0,
      0.8,
      0.1,
      0.1,
      1,
      0.1,
      0.2,
      0.8
    ]
  },
  {
    "ColorSpace": "RGB",
    "Name": "Black-Body Radiation",
    "DefaultMap": true,
    "NanColor": [
      0,
      0.498039215686,
      1
    ],
    "RGBPoints": [
      0,
      0,
      0,
      0,
      0.4,
      0.901960784314,
      0,
      0,
      0.8,
      0.901960784314,
      0.901960784314,
      0,
      1,
      1,
      1,
      1
    ]
  },
  {
    "Annotations": [
      "0",
      "0",
      "1",
      "1"
    ],
    "IndexedColors": [
      1,
      1,
      1,
      0.65,
      0,
      0.65
    ],
    "Name": "KAAMS",
    "Creator": "Kenneth Moreland"
  },
]
)json";

}  // namespace vopt::engine::test_data
