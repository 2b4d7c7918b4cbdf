#include "vtk_peers.hpp"

#include <vtkFlyingEdges3D.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkMarchingCubes.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkSMPTools.h>

#include <sys/resource.h>

#include <chrono>

namespace {
long minor_faults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

template <class Filter>
void run_filter(vtkImageData* image, double iso, int repeat, VtkRun& out) {
  for (int r = 0; r < repeat; ++r) {
    const long f0 = minor_faults();
    const auto a = std::chrono::steady_clock::now();
    vtkNew<Filter> f;
    f->SetInputData(image);
    f->SetValue(0, iso);
    f->ComputeNormalsOff();
    f->ComputeGradientsOff();
    f->ComputeScalarsOff();
    f->Update();
    out.times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
    out.faults.push_back(minor_faults() - f0);
    out.triangles = static_cast<std::uint64_t>(f->GetOutput()->GetNumberOfPolys());
    out.vertices = static_cast<std::uint64_t>(f->GetOutput()->GetNumberOfPoints());
  }
}
}  // namespace

VtkRun run_vtk(const std::string& method, const float* samples, const std::array<std::int64_t, 3>& dims,
               const std::array<double, 3>& spacing, const std::array<double, 3>& origin, double iso, int threads,
               int repeat) {
  vtkSMPTools::Initialize(threads);
  vtkNew<vtkImageData> image;
  image->SetDimensions(static_cast<int>(dims[0]), static_cast<int>(dims[1]), static_cast<int>(dims[2]));
  image->SetSpacing(spacing[0], spacing[1], spacing[2]);
  image->SetOrigin(origin[0], origin[1], origin[2]);
  vtkNew<vtkFloatArray> scalars;
  // Borrow the samples: save = 1 tells VTK not to free them.
  scalars->SetArray(const_cast<float*>(samples), static_cast<vtkIdType>(dims[0] * dims[1] * dims[2]), 1);
  scalars->SetName("f");
  image->GetPointData()->SetScalars(scalars);
  VtkRun out;
  if (method == "vtk-flying-edges") run_filter<vtkFlyingEdges3D>(image, iso, repeat, out);
  else if (method == "vtk-marching-cubes") run_filter<vtkMarchingCubes>(image, iso, repeat, out);
  return out;
}
