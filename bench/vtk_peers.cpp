#include "vtk_peers.hpp"

#include <vtkFlyingEdges3D.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkMarchingCubes.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkPolyDataAlgorithm.h>
#include <vtkSMPTools.h>
#include <vtkSmartPointer.h>

struct VtkPeer::State {
  vtkNew<vtkImageData> image;
  vtkNew<vtkFloatArray> scalars;
  vtkSmartPointer<vtkPolyDataAlgorithm> filter;
};

namespace {
template <class Filter>
vtkSmartPointer<vtkPolyDataAlgorithm> make_filter(vtkImageData* image, double iso) {
  vtkSmartPointer<Filter> f = vtkSmartPointer<Filter>::New();
  f->SetInputData(image);
  f->SetValue(0, iso);
  f->ComputeNormalsOff();
  f->ComputeGradientsOff();
  f->ComputeScalarsOff();
  return f;
}
}  // namespace

VtkPeer::VtkPeer(const float* samples, const std::array<std::int64_t, 3>& dims, const std::array<double, 3>& spacing,
                 const std::array<double, 3>& origin, int threads)
    : state_(new State) {
  vtkSMPTools::Initialize(threads);
  vtkImageData* image = state_->image;
  image->SetDimensions(static_cast<int>(dims[0]), static_cast<int>(dims[1]), static_cast<int>(dims[2]));
  image->SetSpacing(spacing[0], spacing[1], spacing[2]);
  image->SetOrigin(origin[0], origin[1], origin[2]);
  // Borrow the samples: save = 1 tells VTK not to free them.
  state_->scalars->SetArray(const_cast<float*>(samples), static_cast<vtkIdType>(dims[0] * dims[1] * dims[2]), 1);
  state_->scalars->SetName("f");
  image->GetPointData()->SetScalars(state_->scalars);
}

VtkPeer::~VtkPeer() = default;

bool VtkPeer::knows(const std::string& method) {
  return method == "vtk-flying-edges" || method == "vtk-marching-cubes";
}

void VtkPeer::run(const std::string& method, double iso) {
  state_->filter = method == "vtk-flying-edges" ? make_filter<vtkFlyingEdges3D>(state_->image, iso)
                                                : make_filter<vtkMarchingCubes>(state_->image, iso);
  state_->filter->Update();
}

void VtkPeer::drop() { state_->filter = nullptr; }

std::uint64_t VtkPeer::triangles() const {
  return state_->filter ? static_cast<std::uint64_t>(state_->filter->GetOutput()->GetNumberOfPolys()) : 0;
}

std::uint64_t VtkPeer::vertices() const {
  return state_->filter ? static_cast<std::uint64_t>(state_->filter->GetOutput()->GetNumberOfPoints()) : 0;
}

std::string VtkPeer::backend() { return vtkSMPTools::GetBackend(); }

int VtkPeer::estimated_threads() { return vtkSMPTools::GetEstimatedNumberOfThreads(); }
