#pragma once

// A measure a problem reports of each evaluation besides its fitness (a gait's duty factors, its
// speed): what quality-diversity methods take their behaviour descriptors from.
namespace evowalk {

struct Measure {
  const char* name;
  const char* unit;
  double lower, upper;  // the default range of a descriptor taken from it
  const char* meaning;
};

}  // namespace evowalk
